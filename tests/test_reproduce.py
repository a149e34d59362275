"""``learch-nav reproduce``: the quick run writes every figure, CSV and claim verdict, and the
same CSVs (seconds aside) when its units of work run in local processes or on a real Dask
LocalCluster of worker processes."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from learch.repro import claims, experiments, units
from learch.repro.records import (
    BehaviourResult, Curves, GatewayResult, LateFinish, SettingResult, SimpleResult,
)
from learch.repro.settings import (
    FEATURE_SETS_FIG7, FIGURES, GOAL_CANDIDATES, NOISE_LEVELS, SIMPLE_SETTINGS,
)
from learch.core.scenario import load_scenario

CLAIM_KEYS = (
    "why-refinement", "refinement", "perception-only-stuck", "gateway-yield", "gateway-cut-in",
    "goal-features", "steps-similar", "turns-less", "trapped-less", "collides-less",
)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "learch", *args], capture_output=True,
                          text=True)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    out = tmp_path_factory.mktemp("reproduce") / "out"
    result = _cli("reproduce", "--quick", "--no-progress", "--out", str(out))
    return out, result


def _csv_without_seconds(path: Path) -> list[dict]:
    """The rows of a CSV without its wall-clock ``seconds`` column."""
    with open(path, newline="") as handle:
        return [{k: v for k, v in row.items() if k != "seconds"}
                for row in csv.DictReader(handle)]


def _same_csvs(serial: Path, other: Path) -> None:
    names = sorted(p.name for p in serial.glob("*.csv"))
    assert len(names) == len(FIGURES) + 1  # every figure's and test_behaviour.csv
    assert names == sorted(p.name for p in other.glob("*.csv"))
    for name in names:
        assert _csv_without_seconds(other / name) == _csv_without_seconds(serial / name), name


@pytest.mark.slow
def test_quick_run_succeeds(quick_run):
    out, result = quick_run
    assert result.returncode == 0, result.stderr[-3000:]
    assert "RESULTS.md" in result.stdout
    assert result.stdout.splitlines()[0] == ("reproducing the paper's experiments (quick sizes) "
                                             "on this process")


@pytest.mark.slow
@pytest.mark.parametrize("where, says", [
    (["--jobs", "2"], "on 2 local processes"),
    (["--cluster", "local:2"], "on a local Dask cluster of 2 worker processes"),
])
def test_local_processes_and_a_dask_cluster_give_the_serial_csvs(quick_run, tmp_path, where,
                                                                 says):
    serial, _ = quick_run
    result = _cli("reproduce", "--quick", "--no-progress", "--out", str(tmp_path), *where)
    assert result.returncode == 0, result.stderr[-3000:]
    assert says in result.stdout.splitlines()[0]
    _same_csvs(serial, tmp_path)
    # The claims' verdicts printed after the run, too.
    assert result.stdout.splitlines()[1:-1] == _cli_verdicts(serial)


def _cli_verdicts(out: Path) -> list[str]:
    """The verdict lines ``reproduce`` printed for the run in ``out`` (from RESULTS.md)."""
    verdicts = []
    for line in (out / "RESULTS.md").read_text().splitlines():
        if line.startswith("- **"):
            figure, _, rest = line[4:].partition(", `")
            key, _, rest = rest.partition("`: ")
            verdicts.append(f"{figure:>12}  {key:<22} {rest.partition('.**')[0]}")
    return verdicts


@pytest.mark.slow
@pytest.mark.parametrize("name", FIGURES)
def test_every_figure_has_a_csv_and_a_png(quick_run, name):
    out, _ = quick_run
    with open(out / f"{name}.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert rows, f"{name}.csv has no data rows"
    with Image.open(out / f"{name}.png") as image:
        image.load()
        assert image.format == "PNG"
        width, height = image.size
        assert width > 200 and height > 100
        # Not a blank canvas: a drawn figure has many distinct colours.
        assert len(image.convert("RGB").getcolors(maxcolors=1 << 16) or range(1 << 16)) > 10


@pytest.mark.slow
def test_results_page_links_every_figure_and_grades_every_claim(quick_run):
    out, _ = quick_run
    text = (out / "RESULTS.md").read_text()
    for name in FIGURES:
        if name in ("fig1_refinement_need", "fig2_policies", "fig3_error_with_loss",
                    "fig7_feature_sets", "fig8_smoothness", "fig10_steps", "fig11_trap",
                    "fig4_gateway_yield", "fig5_gateway_cut_in"):
            assert f"]({name}.png)" in text, f"RESULTS.md does not show {name}.png"
    lines = [line for line in text.splitlines() if line.startswith("- **")]
    for key in CLAIM_KEYS:
        matching = [line for line in lines if f"`{key}`" in line]
        assert len(matching) == 1, f"claim {key}: {len(matching)} lines"
        line = matching[0]
        assert any(f": {verdict}.**" in line for verdict in experiments.VERDICTS), line
        assert any(ch.isdigit() for ch in line.split("Here:", 1)[1]), line


@pytest.mark.slow
def test_results_page_records_the_versions_it_ran_with(quick_run):
    from importlib import metadata

    out, _ = quick_run
    lines = [line for line in (out / "RESULTS.md").read_text().splitlines()
             if line.startswith("Versions: ")]
    assert len(lines) == 1
    for name in ("numpy", "scikit-learn", "learch-nav"):
        assert f"{name} {metadata.version(name)}" in lines[0]


@pytest.mark.slow
def test_rerun_of_one_experiment_gives_the_same_numbers(quick_run):
    """Fixed seeds: Fig. 1 recomputed in-process matches the CSV the CLI wrote."""
    out, _ = quick_run
    curves = experiments.fig1_refinement_need(experiments.QUICK)
    with open(out / "fig1_refinement_need.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    again = curves.runs["original LEARCH"]
    assert len(rows) == len(again)
    for written, computed in zip(rows, again):
        assert float(written["error_with_loss"]) == pytest.approx(computed["error_with_loss"],
                                                                  abs=1e-5)
        assert float(written["classifier_error"]) == pytest.approx(
            computed["classifier_error"], abs=1e-5)


def test_out_that_is_a_file_is_a_one_line_error(tmp_path):
    target = tmp_path / "taken"
    target.write_text("x")
    result = _cli("reproduce", "--quick", "--out", str(target))
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1
    assert "--out" in result.stderr and "not a folder" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("where, message", [
    (["--jobs", "0"], "--jobs: must be at least 1, got 0"),
    (["--cluster", "local:0"], "--cluster: expected local:K with K a number of workers >= 1"),
])
def test_bad_jobs_or_cluster_is_a_one_line_error(tmp_path, where, message):
    result = _cli("reproduce", "--quick", "--out", str(tmp_path / "out"), *where)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and message in result.stderr
    assert not (tmp_path / "out").exists()


def test_jobs_and_cluster_together_is_a_usage_error(tmp_path):
    result = _cli("reproduce", "--quick", "--out", str(tmp_path), "--jobs", "2",
                  "--cluster", "local:2")
    assert result.returncode == 2
    assert "not allowed with argument" in result.stderr


def test_missing_out_is_a_usage_error():
    result = _cli("reproduce", "--quick")
    assert result.returncode == 2
    assert "--out" in result.stderr


def test_complex_test_starts_are_never_training_starts():
    scenario = load_scenario("complex")
    for extra, held in ((0, 2), (7, 8)):
        train, test = experiments.split_complex_starts(scenario, extra, held)
        assert len(test) == held and len(train) == len(scenario.starts) + extra
        assert not set(train) & set(test)
        assert all(scenario.is_free(cell) for cell in train + test)
        assert not set(test) & set(scenario.waypoints)
        assert (train, test) == experiments.split_complex_starts(scenario, extra, held)


# --------------------------------------------------------------------------------------------
# The units of work: plain data in, plain data out


def _is_plain(value) -> bool:
    """Dicts with string keys, lists, strings, numbers, booleans and None only."""
    if isinstance(value, dict):
        return all(isinstance(k, str) and _is_plain(v) for k, v in value.items())
    if isinstance(value, list):
        return all(_is_plain(v) for v in value)
    return value is None or isinstance(value, (str, int, float, bool))


@pytest.mark.parametrize("sizes", [experiments.QUICK, experiments.FULL])
def test_a_run_is_named_by_plain_data(sizes):
    job = units.job_data(sizes)
    assert json.loads(json.dumps(job)) == job and _is_plain(job)
    assert units.sizes_of(json.loads(json.dumps(job))) == sizes
    for chosen in GOAL_CANDIDATES:
        keys = units.first_keys(sizes) + units.second_keys(sizes, chosen)
        assert len(set(keys)) == len(keys)
        for key in keys:
            assert isinstance(key, tuple) and key[0] in units.UNITS
            assert all(isinstance(part, (str, int, float)) for part in key)
            assert units.unit_label(key)
        assert {("learch", chosen, n) for n in sizes.steps} <= set(keys)


def test_the_second_group_waits_for_both_selection_units():
    sizes = experiments.QUICK
    first = {("selection", GOAL_CANDIDATES[0]): {}}
    assert units.next_keys(sizes, ("fig1",), {}) == []
    assert units.next_keys(sizes, ("selection", GOAL_CANDIDATES[0]), first) == []
    row = {"waypoints_reached": 3, "successes": 1, "training_error": 0.2}
    results = {("selection", f): row | {"feature_set": f, "waypoints_reached": 3 + i}
               for i, f in enumerate(GOAL_CANDIDATES)}
    added = units.next_keys(sizes, ("selection", GOAL_CANDIDATES[0]), results)
    best = GOAL_CANDIDATES[-1]
    assert added == units.second_keys(sizes, best)
    assert added[0] == ("learch", best, max(sizes.steps))  # the longest unit first


@pytest.mark.parametrize("key", [("gateway", 4), ("setting", 0.15, 3), ("fig2-demonstrator",)])
def test_a_unit_is_a_plain_function_of_its_arguments(key):
    job = units.job_data(experiments.QUICK)
    first = units.run_unit(job, key)
    assert _is_plain(first)
    again = units.run_unit(json.loads(json.dumps(job)), tuple(json.loads(json.dumps(key))))
    assert _without_seconds(again) == _without_seconds(first)


def _without_seconds(value):
    """``value`` without the wall-clock ``seconds`` of training histories."""
    if isinstance(value, dict):
        return {k: _without_seconds(v) for k, v in value.items() if k != "seconds"}
    if isinstance(value, list):
        return [_without_seconds(v) for v in value]
    return value


def test_a_gateway_record_replays_the_unit_s_commands():
    from learch.repro.gateways import gateway_record, gateway_run

    run = gateway_run(experiments.QUICK, 5)
    record = gateway_record(run)
    assert record.scenario.name == "gateway-cut-in" and record.start == tuple(run["start"])
    assert [w.last_command for w in record.worlds[1:]] == run["commands"]
    assert record.success == record.worlds[-1].done
    assert record.worlds[0].robot == record.start


def test_a_worker_refuses_other_data_formats():
    job = units.job_data(experiments.QUICK) | {"format": 0}
    with pytest.raises(ValueError, match="install the same learch-nav on every worker"):
        units.run_unit(job, ("fig2-demonstrator",))


def test_quick_sizes_are_smaller_than_full():
    quick, full = experiments.QUICK, experiments.FULL
    assert set(quick.steps) == {1, 5} and set(full.steps) == {1, 2, 3, 4, 5}
    assert quick.complex_iter < full.complex_iter and quick.simple_iter < full.simple_iter


# --------------------------------------------------------------------------------------------
# One test per claim function, on small synthetic records whose verdict is known.


def _history(**columns) -> list[dict]:
    """Rows of a training curve: ``iteration`` 1.. and one list per field."""
    n = len(next(iter(columns.values())))
    return [{"iteration": i + 1} | {k: v[i] for k, v in columns.items()} for i in range(n)]


def _curves(runs: dict[str, list[dict]]) -> Curves:
    return Curves(runs=runs, n_instances={k: 100 for k in runs})


def test_why_refinement_needs_a_falling_loss_and_a_classifier_near_chance():
    good = claims.why_refinement(_curves({"original LEARCH": _history(
        error_with_loss=[1.0, 0.7, 0.5], classifier_error=[0.1, 0.3, 0.45])}))
    assert good.verdict == claims.REPRODUCED and good.analysis == ""
    assert "peaks at 0.450" in good.evidence
    bad = claims.why_refinement(_curves({"original LEARCH": _history(
        error_with_loss=[0.5, 0.7, 0.9], classifier_error=[0.1, 0.2, math.nan])}))
    assert bad.verdict == claims.NOT_REPRODUCED
    assert "0.500 to 0.900" in bad.analysis and "below 0.4 in all 2 iterations" in bad.analysis


def _setting(setting: int, noise: float, mismatches: int, *, unavoidable: int = 2,
             stops: int = 0, success: float = 1.0, stuck: float = 0.0,
             refined_from: int | None = None) -> SettingResult:
    n = 40
    history = _history(
        mismatches_without_loss=[mismatches + 3, mismatches, mismatches],
        refined=[refined_from is not None and i + 1 >= refined_from for i in range(3)],
        n_instances=[n] * 3, n_pairs=[n, 30, 30] if refined_from else [n] * 3,
        error_with_loss=[0.5, 0.3, 0.2])
    policy = {(0, i): "stop" if i < stops else "up" for i in range(5)}
    return SettingResult(
        setting=setting, feature_set=dict((s, f) for s, f, _ in SIMPLE_SETTINGS)[setting],
        refine="auto" if setting == 3 else "never", noise=noise, history=history,
        mismatches=mismatches, unavoidable=unavoidable, n_instances=n, policy=policy,
        success_rate=success, stuck_rate=stuck)


def _simple(mismatches: dict[tuple[int, float], int], **setting_one) -> SimpleResult:
    settings = []
    for noise in NOISE_LEVELS:
        settings.append(_setting(1, noise, 20, **setting_one))
        settings.append(_setting(2, noise, mismatches[(2, noise)]))
        settings.append(_setting(3, noise, mismatches[(3, noise)], refined_from=2))
    return SimpleResult(scenario=load_scenario("simple-static"), demonstrator={},
                        settings=settings)


def test_refinement_is_reproduced_only_when_it_cuts_mismatches_at_both_noise_levels():
    consistent, noisy = NOISE_LEVELS
    cut = _simple({(2, consistent): 8, (3, consistent): 3, (2, noisy): 9, (3, noisy): 4})
    claim = claims.refinement(cut)
    assert claim.verdict == claims.REPRODUCED and claim.analysis == ""
    same = _simple({(2, consistent): 5, (3, consistent): 5, (2, noisy): 9, (3, noisy): 9})
    claim = claims.refinement(same)
    assert claim.verdict == claims.NOT_REPRODUCED
    assert "refinement changed neither count" in claim.evidence
    # From the records: 3 above the floor of 2, refinement on from iteration 2 dropping 10 of
    # 40 pairs, the count final from iteration 2, which is not before refinement switched on.
    assert "ends 3 mismatches above the floor of 2 unavoidable" in claim.analysis
    assert "on from iteration 2 and drops 10 of the 40 pairs" in claim.analysis
    assert "before refinement switches on" not in claim.analysis
    assert "here it is 3 (noise 0), 7 (noise 0.15)" in claim.analysis
    half = _simple({(2, consistent): 5, (3, consistent): 5, (2, noisy): 9, (3, noisy): 4})
    claim = claims.refinement(half)
    assert claim.verdict == claims.PARTLY
    assert "At noise 0 " in claim.analysis and "At noise 0.15 " not in claim.analysis


def test_perception_only_stuck_needs_stops_that_get_stuck():
    counts = {(2, n): 5 for n in NOISE_LEVELS} | {(3, n): 5 for n in NOISE_LEVELS}
    stuck = claims.perception_only_stuck(_simple(counts, stops=2, success=0.4, stuck=0.6))
    assert stuck.verdict == claims.REPRODUCED
    assert "stop in 2 of 5 cells" in stuck.evidence and stuck.analysis == ""
    moving = claims.perception_only_stuck(_simple(counts, stops=0, success=1.0, stuck=0.0))
    assert moving.verdict == claims.NOT_REPRODUCED
    assert "learns no stop" in moving.analysis
    assert "no more starts than setting 1" in moving.analysis


def _gateway(commands: str, demo: str, collisions: int = 0) -> GatewayResult:
    return GatewayResult(
        figure=4, scenario=load_scenario("gateway-yield"), style="smooth", start=(1, 0),
        train_starts=[(0, 0), (3, 0)], worlds=[], commands=commands.split(),
        demo_commands=demo.split(), success=True, collisions=collisions, demo_collisions=0)


def test_gateway_needs_a_clean_pass_in_the_demonstrated_style():
    demo = "stop stop right up up up"
    same = claims.gateway(_gateway(demo, demo))
    assert same.key == "gateway-yield" and same.verdict == claims.REPRODUCED
    assert same.analysis == ""
    own = claims.gateway(_gateway("right up stop up stop up", demo))
    assert own.verdict == claims.PARTLY
    assert "waits 2 ticks before its first move and then moves without stopping" in own.analysis
    assert "moves at once and stops 2 times after it" in own.analysis
    assert "first differ at tick 0" in own.analysis and "2 other starts" in own.analysis
    crash = claims.gateway(_gateway("right up stop up stop up", demo, collisions=2))
    assert crash.verdict == claims.NOT_REPRODUCED and "2 collisions" in crash.analysis


def _errors(**finals) -> Curves:
    """Curves that end at the given errors without loss, after a slope of 12 iterations."""
    return _curves({k.replace("_", "+").replace("N", "N="): _history(
        error_without_loss=[v + 0.01 * (12 - i) for i in range(12)],
        error_with_loss=[0.5] * 12, classifier_error=[0.4] * 12) for k, v in finals.items()})


def test_goal_features_need_the_paper_order():
    window, control, goal = FEATURE_SETS_FIG7

    def curves(errors):
        return _curves({k: _history(error_without_loss=[e + 0.1, e]) for k, e in
                        zip((window, control, goal), errors)})

    assert claims.goal_features(curves((0.6, 0.5, 0.2))).verdict == claims.REPRODUCED
    swapped = claims.goal_features(curves((0.5, 0.9, 0.2)))
    assert swapped.verdict == claims.PARTLY
    assert "adding control to perception raises it (0.500 to 0.900)" in swapped.analysis
    assert "Over the last 2 iterations the means are" in swapped.analysis
    worst = claims.goal_features(curves((0.2, 0.4, 0.6)))
    assert worst.verdict == claims.NOT_REPRODUCED
    assert "do not give the lowest error (0.600 against 0.200)" in worst.analysis


def test_steps_similar_needs_close_errors_with_n1_highest():
    good = claims.steps_similar(_errors(N1=0.22, N3=0.20, N5=0.19))
    assert good.verdict == claims.REPRODUCED and good.analysis == ""
    low = claims.steps_similar(_errors(N1=0.19, N3=0.20, N5=0.22))
    assert low.verdict == claims.PARTLY
    assert "similar, but N=5, not N=1, ends highest" in low.analysis
    # Each curve falls by 0.01 per iteration: the analysis says so, over its last 10.
    assert "move by 0.010 per iteration" in low.analysis and "last 10 iterations" in low.analysis
    apart = claims.steps_similar(_errors(N1=0.1, N5=0.4))
    assert apart.verdict == claims.NOT_REPRODUCED
    assert "spread over 0.300, more than 0.05 and N=5, not N=1" in apart.analysis


def _row(policy: str, test: str, *, episodes: int = 4, success: float = 1.0,
         collisions: float = 0.0, stuck: float = 0.0, changes: float = 2.0, moves: float = 10.0,
         near: int = 0) -> dict:
    return {"policy": policy, "test": test, "episodes": episodes, "success_rate": success,
            "collisions": collisions, "stuck_rate": stuck, "direction_changes": changes,
            "moves": moves, "failed_near_goal": near}


def _behaviour(rows, late=(), done=None) -> BehaviourResult:
    return BehaviourResult(rows=list(rows), paths={}, train_starts=[], test_starts=[],
                           late_finishes=list(late), done_log_costs=done or {})


STEPS = (1, 5)
TESTS = ("complex (held-out starts)", "smooth-turn", "trap")


def _policies(lo: dict, hi: dict, test_overrides: dict | None = None):
    """Rows of N=1 (``lo``), N=5 (``hi``) and the demonstrator on every test set."""
    test_overrides = test_overrides or {}
    for test in TESTS:
        yield _row("LEARCH N=1", test, **(lo | test_overrides.get(("lo", test), {})))
        yield _row("LEARCH N=5", test, **(hi | test_overrides.get(("hi", test), {})))
        yield _row("demonstrator", test, changes=1.0)


def test_turns_less_compares_direction_changes_per_move():
    smoother = _behaviour(_policies({"changes": 4.0}, {"changes": 2.0}))
    assert claims.turns_less(smoother, STEPS).verdict == claims.REPRODUCED
    # N=5 turns less per move only because it hardly moves: still not smoother.
    frozen = _behaviour(_policies({"changes": 4.0}, {"changes": 3.0, "moves": 5.0}))
    claim = claims.turns_less(frozen, STEPS)
    assert claim.verdict == claims.NOT_REPRODUCED
    assert "N=5 succeeds in every test episode" in claim.analysis
    assert "N=1 has +0.300 and N=5 +0.500" in claim.analysis
    assert "N=5 turns more than N=1 overall and more on smooth-turn" in claim.analysis


def test_trapped_less_reads_the_trap_and_the_collisions_there():
    trapped = {("lo", "trap"): {"stuck": 1.0, "success": 0.0}}
    freed = _behaviour(_policies({}, {}, trapped))
    assert claims.trapped_less(freed, STEPS).verdict == claims.REPRODUCED
    both = {("lo", "trap"): {"collisions": 1.0}, ("hi", "trap"): {"collisions": 2.0}}
    claim = claims.trapped_less(_behaviour(_policies({}, {}, both)), STEPS)
    assert claim.verdict == claims.NOT_REPRODUCED
    assert "On trap N=1 is not trapped either (0.000 vs 0.000)" in claim.analysis
    assert "with 1.0 and 2.0 collisions per episode" in claim.analysis


def test_collides_less_and_the_analysis_of_late_finishes():
    fewer = _behaviour(_policies({"collisions": 2.0}, {"collisions": 1.0}))
    assert claims.collides_less(fewer, STEPS).verdict == claims.REPRODUCED
    # N=5 fails 2 of 12 episodes, both next to the waypoint; one final plan finishes at step 3
    # where step 1 was possible, costing 1.5 less; finished steps score +1 each at steps 2, 3.
    late = LateFinish(policy="LEARCH N=5", chosen_finish=3, earliest_finish=1,
                      chosen_log_cost=1.0, earliest_log_cost=2.5)
    more = _behaviour(
        _policies({"collisions": 1.0}, {"collisions": 2.0},
                  {("hi", "trap"): {"success": 0.5, "near": 2}}),
        late=[late], done={"LEARCH N=5": (0.0, 1.0, 1.0)})
    claim = claims.collides_less(more, STEPS)
    assert claim.verdict == claims.NOT_REPRODUCED
    assert "N=5 fails 2 of 12 test episodes, 2 of them ending within 2 cells" in claim.analysis
    assert "costs 1.50 more in log-cost on average, +2.00 of it from the steps after its " \
           "finish and -0.50 from the steps up to it" in claim.analysis
    assert "+1.00, +1.00 at steps 2-3" in claim.analysis
    assert "the finished steps make finishing early dearer" in claim.analysis
    assert "collides more than N=1 on 3 of 3 test sets" in claim.analysis


def test_done_log_costs_are_the_cost_of_a_finished_plan():
    """The per-step log-costs of the done vector add up to the model's plan from a done world."""
    from learch.expert.demonstrator import Demonstrator
    from learch.learn.learner import Learch
    from learch.repro.behaviour import done_log_costs

    scenario = load_scenario("simple-static")
    demos = [Demonstrator().demonstrate(scenario, start=tuple(s), seed=i)
             for i, s in enumerate(scenario.starts[:6])]
    model = Learch(n_steps=3, feature_set="rays+control", n_iter=5, random_state=0).fit(demos)
    done = done_log_costs(model, scenario)
    assert len(done) == 3 and any(v != 0 for v in done)
    plan = model.plan(demos[0].worlds()[-1])
    assert plan.commands == ("stop", "stop", "stop")
    assert plan.log_cost == pytest.approx(sum(done))
