"""The Gymnasium part of ``learch-nav bench`` (learch.repro.bench_gym): its JSON shape and its
lines on a quick run (speed itself is never asserted: it lives in bench)."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from learch.repro.bench import format_table  # noqa: E402
from learch.repro.bench_gym import MaskedRandom, format_gym, run_gym_benchmark  # noqa: E402


@pytest.fixture(scope="module")
def quick_gym():
    return run_gym_benchmark(quick=True)


def positive(value) -> bool:
    return isinstance(value, float) and math.isfinite(value) and value > 0


def test_every_figure_is_there_per_cpu_and_wall_second(quick_gym):
    for name in ("single", "do_nothing", "reference", "sample_mask"):
        assert set(quick_gym["single"][name]) == {"wall", "cpu"}
        assert all(positive(v) for v in quick_gym["single"][name].values())
    for mode in ("vector_entry_point", "sync"):
        assert all(positive(v) for v in quick_gym["vector"][mode].values())
    assert quick_gym["vector"]["copies"] == 1024
    for clock in ("wall", "cpu"):
        ratios = quick_gym["ratios"][clock]
        assert ratios["single_over_do_nothing"] == pytest.approx(
            quick_gym["single"]["single"][clock] / quick_gym["single"]["do_nothing"][clock])
    assert len(quick_gym["load_average"]) == 3


def test_a_quick_run_is_not_judged_and_its_lines_name_every_figure(quick_gym):
    assert [t["name"] for t in quick_gym["targets"]] == ["single_steps_per_s",
                                                         "vector_steps_per_s"]
    assert all(t["met"] is None for t in quick_gym["targets"])
    text = "\n".join(format_gym(quick_gym))
    for words in ("learch-nav/complex-v0", "do-nothing env", "reference path",
                  "action_space.sample(mask=...)", "make_vec over 1,024 copies", "load average"):
        assert words in text
    assert format_gym({"skipped": "gymnasium is not installed"}) == [
        "Gymnasium: skipped: gymnasium is not installed"]


def test_the_bench_table_carries_the_gym_targets(quick_gym):
    result = {
        "scenario": "complex", "quick": False, "seconds": 1.0, "machine": {"cpus": 2},
        "act_ms": {"fast": {}, "exhaustive": {}}, "act_calls": {"fast": {}, "exhaustive": {}},
        "act_speedup": {}, "act_searches_agree": True, "train_iteration_s": {},
        "cache_build_s": {}, "train_instances": {}, "peak_rss_mb": 100.0,
        "beyond": {"off": 2.0, "shield": 2.5, "shared": 4.0, "iteration_1_s": 0.1,
                   "shared_iteration_s": 0.3, "indexed_iteration_s": 0.4},
        "targets": [], "gym": dict(quick_gym, targets=[
            {"what": "single", "target": ">= 50000", "measured": 40000.0, "met": False}]),
    }
    text = format_table(result)
    assert "do-nothing env" in text and "MISSED" in text


def test_the_masked_random_policy_picks_only_valid_actions_and_all_of_them():
    policy = MaskedRandom(seed=0)
    mask = np.array([1, 0, 1, 0, 1], dtype=np.int8)
    assert {policy(mask) for _ in range(300)} == {0, 2, 4}
    masks = np.array([[0, 0, 1, 0, 0], [1, 1, 0, 0, 0]] * 200, dtype=np.int8)
    picks = policy.batch(masks)
    assert set(picks[0::2].tolist()) == {2} and set(picks[1::2].tolist()) == {0, 1}
