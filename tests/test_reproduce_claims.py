"""The claim functions of ``reproduce`` (learch.repro.claims, learch.repro.behaviour_claims),
one test each, on small synthetic records whose verdict is known."""

from __future__ import annotations

import math

import pytest

from learch.repro import claims
from learch.repro.records import (
    BehaviourResult, Curves, GatewayResult, LateFinish, SettingResult, SimpleResult,
)
from learch.repro.settings import FEATURE_SETS_FIG7, NOISE_LEVELS, SIMPLE_SETTINGS
from learch.core.scenario import load_scenario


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
