"""The benchmark's JSON shape on a quick run (timings are never asserted: speed lives in bench)."""

from __future__ import annotations

import json
import math

import pytest

from learch.repro.bench import instance_count, training_set
from learch.cli import main
from learch.expert.demonstrator import Demonstrator
from learch.core.scenario import load_scenario


@pytest.fixture(scope="module")
def quick_result():
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["bench", "--quick", "--json"])
    assert code == 0, err.getvalue()
    return json.loads(out.getvalue())


def positive(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value) and value > 0


def test_documented_keys(quick_result):
    r = quick_result
    for search in ("fast", "exhaustive"):
        assert sorted(r["act_ms"][search]) == ["1", "2", "3", "4", "5"]
        assert all(positive(v) for v in r["act_ms"][search].values())
    assert positive(r["act_speedup"]["5"])
    for n in ("1", "5"):
        assert sorted(r["train_iteration_s"][n]) == ["2000", "500"]
        assert all(positive(v) for v in r["train_iteration_s"][n].values())
        assert all(positive(v) for v in r["cache_build_s"][n].values())
    assert positive(r["peak_rss_mb"])


def test_quick_run_is_not_judged_and_searches_agree(quick_result):
    assert quick_result["quick"] is True
    names = {t["name"] for t in quick_result["targets"]}
    assert names == {"act_ms_fast_5", "act_speedup_5", "train_iteration_s_5_2000",
                     "train_ratio_5_1_2000"}
    assert all(t["met"] is None for t in quick_result["targets"])
    assert quick_result["act_searches_agree"] is True
    # The quick run uses a tenth of the instances, and says so.
    assert quick_result["train_instances"]["5"] == {"500": 50, "2000": 200}


@pytest.mark.parametrize("n_steps", [1, 3, 5])
def test_training_set_has_exactly_the_instances_asked_for(n_steps):
    scenario = load_scenario("complex")
    pool = [Demonstrator().demonstrate(scenario, seed=s) for s in range(3)]
    total = instance_count(pool, n_steps)
    for target in (1, 40, total - 7, total):
        assert instance_count(training_set(pool, n_steps, target), n_steps) == target
    with pytest.raises(ValueError, match="only"):
        training_set(pool, n_steps, total + 1)


def test_table_reports_every_target(capsys):
    from learch.repro.bench import format_table

    result = {
        "scenario": "complex", "quick": False, "seconds": 1.0, "machine": {"cpus": 2},
        "act_ms": {"fast": {"5": 2.0}, "exhaustive": {"5": 50.0}},
        "act_calls": {"fast": {"5": 10}, "exhaustive": {"5": 2}},
        "act_speedup": {"5": 25.0}, "act_searches_agree": True,
        "train_iteration_s": {"5": {"2000": 3.0}}, "cache_build_s": {"5": {"2000": 1.0}},
        "train_instances": {"5": {"2000": 2000}}, "peak_rss_mb": 100.0,
        "targets": [
            {"what": "act() at N=5", "target": "<= 5", "measured": 2.0, "met": True},
            {"what": "speedup", "target": ">= 50", "measured": 25.0, "met": False},
        ],
    }
    text = format_table(result)
    assert "met" in text and "MISSED" in text and "25x" in text
