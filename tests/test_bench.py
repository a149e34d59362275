"""The benchmark's JSON shape on a quick run (timings are never asserted: speed lives in bench)."""

from __future__ import annotations

import json
import math
import statistics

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
                     "train_ratio_5_1_2000", "act_ms_shield_5", "act_ms_shared_5",
                     "act_shield_ratio_5", "train_ratio_shared_5_1"}
    beyond = quick_result["beyond"]
    wall = {"off", "shield", "shared", "iteration_1_s", "shared_iteration_s", "indexed_iteration_s"}
    # Each figure also per CPU second (a shared machine inflates the wall clock).
    assert set(beyond) == wall | {"off_cpu", "shield_cpu", "shared_cpu", "iteration_1_cpu_s",
                                  "shared_iteration_cpu_s", "indexed_iteration_cpu_s"}
    assert all(value > 0 for value in beyond.values())
    assert all(t["met"] is None and t.get("met_cpu") is None for t in quick_result["targets"])
    assert {t["name"] for t in quick_result["targets"] if "measured_cpu" in t} == {
        "act_ms_shield_5", "act_ms_shared_5", "train_ratio_shared_5_1"}
    assert quick_result["act_searches_agree"] is True
    # The quick run uses a tenth of the instances, and says so.
    assert quick_result["train_instances"]["5"] == {"500": 50, "2000": 200}


@pytest.fixture(scope="module")
def quick_pool():
    """The demonstrations a quick run trains on, made again here."""
    from learch.repro.bench import QUICK, SIZES, _demonstration_pool

    return _demonstration_pool(load_scenario("complex"), max(SIZES) // QUICK["size_divisor"],
                               QUICK["noise"])


def test_the_counted_work_is_the_work_of_these_instances(quick_result, quick_pool):
    """The counts the run reports are those of the demonstrations it is defined to use: the
    pool, the worlds act() is timed on, each training set, the calls made, and the step pairs
    AdaBoost weighs (N of them per instance at N=5)."""
    from learch.repro.bench import QUICK, SIZES

    r = quick_result
    assert r["demonstrations"]["count"] == len(quick_pool)
    assert r["demonstrations"]["worlds_for_act"] == sum(len(d.worlds()) - 1 for d in quick_pool)
    for n in ("1", "5"):
        for size in SIZES:
            wanted = size // QUICK["size_divisor"]
            chosen = training_set(quick_pool, int(n), wanted)
            assert r["train_instances"][n][str(size)] == instance_count(chosen, int(n)) == wanted
    assert r["act_calls"] == {"fast": {n: QUICK["fast_calls"] for n in r["act_ms"]["fast"]},
                              "exhaustive": {str(n): c for n, c in QUICK["exhaustive_calls"].items()}}
    assert r["shared_parts"]["pairs"] == 5 * r["train_instances"]["5"][str(SIZES[0])]


def test_ratios_and_targets_are_the_figures_they_name(quick_result):
    r = quick_result
    approx = pytest.approx
    assert r["act_speedup"] == approx({n: r["act_ms"]["exhaustive"][n] / r["act_ms"]["fast"][n]
                                       for n in r["act_ms"]["fast"]})
    assert r["train_ratio_5_1"] == approx({label: r["train_iteration_s"]["5"][label]
                                           / r["train_iteration_s"]["1"][label]
                                           for label in r["train_iteration_s"]["5"]})
    measured = {t["name"]: t["measured"] for t in r["targets"]}
    beyond = r["beyond"]
    assert measured == approx({
        "act_ms_fast_5": r["act_ms"]["fast"]["5"], "act_speedup_5": r["act_speedup"]["5"],
        "train_iteration_s_5_2000": r["train_iteration_s"]["5"]["2000"],
        "train_ratio_5_1_2000": r["train_ratio_5_1"]["2000"],
        "act_ms_shield_5": beyond["shield"], "act_ms_shared_5": beyond["shared"],
        "act_shield_ratio_5": beyond["shield"] / beyond["off"],
        "train_ratio_shared_5_1": beyond["shared_iteration_s"] / beyond["iteration_1_s"]})
    large = r["train_large"]
    assert large["train_iteration_s"] == approx(statistics.median(large["iterations_s"]))
    assert len(large["iterations_s"]) == 1  # a quick run times one iteration
    assert large["kb_per_instance"] == approx(
        1024 * (large["peak_rss_mb"] - large["imports_rss_mb"]) / large["instances"], abs=0.01)
    assert {t["name"]: t["measured"] for t in large["targets"]} == \
        {"train_iteration_s": large["train_iteration_s"], "peak_rss_mb": large["peak_rss_mb"]}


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
        "beyond": {"off": 2.0, "shield": 2.5, "shared": 4.0, "iteration_1_s": 0.1,
                   "shared_iteration_s": 0.3, "indexed_iteration_s": 0.4},
        "targets": [
            {"what": "act() at N=5", "target": "<= 5", "measured": 2.0, "met": True},
            {"what": "speedup", "target": ">= 50", "measured": 25.0, "met": False},
        ],
    }
    text = format_table(result)
    assert "met" in text and "MISSED" in text and "25x" in text
    assert "shield 2.50 ms" in text and "shared 0.300 s" in text
    assert "parts" not in text  # a result without them (older JSON) still formats
    result["shared_parts"] = {"boost_s": 0.15, "search_s": 0.05, "pairs": 2500}
    text = format_table(result)
    assert "AdaBoost on 2500 step pairs 0.150 s (1.50x N=1)" in text
    assert "loss-augmented search 0.050 s (0.50x N=1)" in text


def test_quick_run_splits_the_shared_iteration_into_its_parts(quick_result):
    parts = quick_result["shared_parts"]
    assert set(parts) == {"boost_s", "search_s", "pairs"}
    assert positive(parts["boost_s"]) and positive(parts["search_s"]) and parts["pairs"] > 0


def test_quick_run_reports_the_large_training_iteration(quick_result):
    large = quick_result["train_large"]
    assert large["label"] == "20000" and large["instances"] == 200
    assert positive(large["train_iteration_s"]) and positive(large["cache_build_s"])
    assert positive(large["peak_rss_mb"])
    assert {t["name"] for t in large["targets"]} == {"train_iteration_s", "peak_rss_mb"}
    assert all(t["met"] is None for t in large["targets"])


def test_quick_run_measures_the_reference_implementation_in_the_same_run(quick_result):
    from learch.repro.reference import REFERENCE_COMMIT

    reference = quick_result["reference"]
    if reference["commit"] is None:
        pytest.skip(f"not a git checkout with the reference commit: {reference['implementation']}")
    assert reference["commit"] == REFERENCE_COMMIT
    large = quick_result["train_large"]
    assert large["reference"]["instances"] == large["instances"] == 200
    assert large["reference"]["library"] != large["library"]  # each imported its own tree
    assert set(large["ratio"]) == {"train_iteration_s", "cache_build_s", "peak_rss_mb",
                                   "kb_per_instance"}
    # Each ratio is this run's figure over the reference's figure of the same run.
    assert large["ratio"] == pytest.approx(
        {key: large[key] / large["reference"][key] for key in large["ratio"]})
    assert all(positive(large["reference"][key]) for key in ("train_iteration_s", "cache_build_s",
                                                              "peak_rss_mb"))
    # Both models acted on the same held-out worlds: every world of the quick check
    # demonstration (the smooth demonstrator, noise 0.3, seed 101), compared one by one.
    held_out = Demonstrator("smooth", noise=0.3).demonstrate(
        load_scenario("complex"), seed=101, created="1970-01-01T00:00:00+00:00")
    agree = large["commands_agree"]
    assert agree["checked"] == len(held_out.worlds()) - 1 and 0 <= agree["same"] <= agree["checked"]
    act = reference["act"]
    assert set(act["ms"]) == set(act["reference_ms"]) == set(act["ratio"]) == {"off", "shield", "shared"}
    assert all(positive(v) for v in (*act["ms"].values(), *act["reference_ms"].values()))
    assert act["ratio"] == pytest.approx({k: act["ms"][k] / act["reference_ms"][k] for k in act["ms"]})
    assert all(c["checked"] == act["calls"] for c in act["commands_agree"].values())
    load = quick_result["load_average"]
    assert len(load["start"]) == len(load["end"]) == 3


def test_table_prints_the_reference_ratios_and_the_load():
    from learch.repro.bench import format_table

    result = {
        "scenario": "complex", "quick": False, "seconds": 1.0, "machine": {"cpus": 2},
        "act_ms": {"fast": {}, "exhaustive": {}}, "act_calls": {"fast": {}, "exhaustive": {}},
        "act_speedup": {}, "act_searches_agree": True, "train_iteration_s": {},
        "cache_build_s": {}, "train_instances": {}, "peak_rss_mb": 100.0,
        "beyond": {"off": 2.0, "shield": 2.5, "shared": 4.0, "iteration_1_s": 0.1,
                   "shared_iteration_s": 0.3, "indexed_iteration_s": 0.4},
        "targets": [],
        "reference": {"implementation": "the library at commit f57834b85d", "commit": "f57834b",
                      "act": {"calls": 10, "ms": {"off": 0.5, "shield": 0.6, "shared": 0.8},
                              "reference_ms": {"off": 1.0, "shield": 2.4, "shared": 4.0},
                              "ratio": {"off": 0.5, "shield": 0.25, "shared": 0.2},
                              "commands_agree": {k: {"same": 9, "checked": 10}
                                                 for k in ("off", "shield", "shared")}}},
        "train_large": {"instances": 20000, "demonstrations": 235, "train_iteration_s": 1.5,
                        "train_iteration_cpu_s": 1.4, "iterations_s": [1.5] * 3,
                        "cache_build_s": 10.0, "cache_build_cpu_s": 9.0, "peak_rss_mb": 900.0,
                        "kb_per_instance": 40.0, "targets": [],
                        "reference": {"train_iteration_s": 6.0, "cache_build_s": 20.0,
                                      "peak_rss_mb": 3000.0, "kb_per_instance": 150.0},
                        "ratio": {"train_iteration_s": 0.25, "cache_build_s": 0.5,
                                  "peak_rss_mb": 0.3, "kb_per_instance": 0.27},
                        "commands_agree": {"same": 290, "checked": 300}},
        "load_average": {"start": [1.5, 1.0, 0.5], "end": [2.0, 1.25, 0.75]},
    }
    text = format_table(result)
    assert "new / reference: iteration 0.25x, cache build 0.50x, peak RSS 0.30x" in text
    assert "equal on 290 of 300 held-out worlds" in text
    assert "40.0 KB per instance" in text
    assert "reference   2.400   new / reference 0.25x   same command 9/10" in text
    assert "at the start 1.50, 1.00, 0.50; at the end 2.00, 1.25, 0.75" in text


@pytest.fixture(scope="module")
def scale_result():
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["bench", "--scale", "--quick", "--json"])
    assert code == 0, err.getvalue()
    return json.loads(out.getvalue())


def test_scale_quick_run_reports_every_size(scale_result):
    from learch.repro.scale import CASES, QUICK_CASES, QUICK_SIZES

    r = scale_result
    assert r["quick"] is True and r["reference"] is not None
    assert list(r["demonstrator"]) == [f"{s}x{a}" for s, a in CASES]
    for (side, agents), entry in zip(QUICK_CASES, r["demonstrator"].values()):
        assert (entry["side"], entry["agents"]) == (side, agents)
        for kind in ("new", "reference"):
            for noise in ("noise_0", "noise_0.1"):
                run = entry[kind][noise]
                assert positive(run["seconds"]) and positive(run["peak_rss_mb"])
                assert len(run["ticks_each"]) == 3  # one demonstration per start
        # The previous demonstrator, run beside the new one, demonstrates the same commands.
        assert entry["same_plans"] == {"noise_0": True, "noise_0.1": True}
        assert all(positive(v) for ratio in entry["ratio"].values() for v in ratio.values())
    assert sorted(r["learner"], key=int) == ["25", "50", "100"]
    for label, side in zip(("25", "50", "100"), QUICK_SIZES):
        learner = r["learner"][label]
        assert learner["side"] == side and learner["instances"] > 0
        assert positive(learner["act_ms"]) and positive(learner["train_iteration_s"])
        assert positive(learner["peak_rss_mb"])
    assert all(positive(v) for v in r["baseline_rss_mb"].values())
    assert {t["name"] for t in r["targets"]} == {"seconds", "peak_rss_mb"}
    assert all(t["met"] is None and t.get("met_cpu") is None for t in r["targets"])
    assert [positive(t["measured_cpu"]) for t in r["targets"] if t["name"] == "seconds"] == [True, True]


def test_scale_table_names_each_size(scale_result):
    from learch.repro.scale import format_scale

    text = format_scale(scale_result)
    assert "demonstrator" in text and "learner" in text and "reference" in text
    rows = {tuple(line.split()[:2]) for line in text.splitlines()}
    for entry in scale_result["demonstrator"].values():
        assert (str(entry["side"]), str(entry["agents"])) in rows
    assert " NO" not in text


def test_scale_worlds_are_deterministic_and_open():
    from learch.expert import Demonstrator
    from learch.repro.scale import load_scale_world, scale_world

    assert scale_world(20, 3) == scale_world(20, 3) != scale_world(20, 4)
    world = load_scale_world(20, 3)
    assert world.width == world.height == 20 and not world.obstacles.any()
    assert len(world.agents) == 10 and world.horizon == 160
    assert {a.motion.kind for a in world.agents} == {"script", "ahead"}
    demo = Demonstrator().demonstrate(world, start=world.starts[0])
    assert demo.worlds()[-1].done
    crowded = load_scale_world(20, 3, agents=14)
    assert len(crowded.agents) == 14 and crowded.name != world.name
    assert load_scale_world(200, 0, agents=0).horizon == 1000  # the scenario limit
    # The largest world of bench --scale loads (200 agents: within the limit of 400).
    assert len(load_scale_world(200, 0, agents=200).agents) == 200
