"""Figs. 8 and 11: every policy on every test set (paper 3.5, 4.2; docs/design.md §5).

The policies (LEARCH at each N, the behaviour-cloning baseline, the demonstrator itself) are
rolled out from the held-out starts of ``complex`` and from every listed start of
:data:`learch.repro.settings.TEST_SCENARIOS`, none of which any training demonstration
visits. Besides the per-episode means, two diagnostics of a planning policy's failures feed the
claims' analysis: episodes that end next to the last waypoint (:func:`failed_near_goal`), and
whether the final plan there finishes later than another candidate could
(:func:`late_finish`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np

from learch.core.scenario import Scenario, load_scenario
from learch.core.world import Position, World, initial_world, rollout
from learch.evaluation.episodes import rollout_policy
from learch.repro.records import BehaviourResult, LateFinish
from learch.repro.settings import HELDOUT, TEST_SCENARIOS, Progress, quiet

NEAR_GOAL_RADIUS = 2
"""A failed episode ends "near the goal" within this Manhattan distance of the last waypoint."""


def evaluation_sets(
        test_starts: Sequence[Position]) -> list[tuple[str, Scenario, list[Position]]]:
    """Every test set as ``(label, scenario, starts)``: the held-out starts of ``complex``,
    then every listed start of each of :data:`~learch.repro.settings.TEST_SCENARIOS`."""
    tests = [(HELDOUT, load_scenario("complex"), [tuple(s) for s in test_starts])]
    for name in TEST_SCENARIOS:
        scenario = load_scenario(name)
        tests.append((name, scenario, [tuple(s) for s in scenario.starts]))
    return tests


def policy_behaviour(label: str, policy, test_starts: Sequence[Position],
                     progress: Progress = quiet) -> dict:
    """One policy on every test set, as plain data: its ``rows`` (:func:`summary_row`), its
    first episode per test set as ``paths`` rows ``[test, start, commands]`` and, for a
    planning policy, its ``late_finishes`` (:func:`late_finish`, as dicts)."""
    rows, paths, late_finishes = [], [], []
    for test_name, scenario, starts in evaluation_sets(test_starts):
        progress(f"testing {label} on {test_name}")
        episodes = [rollout_policy(policy, scenario, start) for start in starts]
        row = summary_row(label, test_name, episodes)
        if hasattr(policy, "plan"):
            late = [late_finish(policy, e.worlds()[-1], label)
                    for e in episodes if failed_near_goal(e)]
            late = [dataclasses.asdict(record) for record in late if record is not None]
            row["late_finish"] = len(late)
            late_finishes += late
        rows.append(row)
        paths.append([test_name, list(episodes[0].start), list(episodes[0].commands)])
    return {"rows": rows, "paths": paths, "late_finishes": late_finishes}


def behaviour_record(parts: Sequence[dict], train_starts: Sequence[Position],
                     test_starts: Sequence[Position],
                     done_log_costs: dict[str, Sequence[float]]) -> BehaviourResult:
    """Figs. 8 and 11 from :func:`policy_behaviour`'s results in policy order, the episodes'
    worlds replayed from their commands."""
    scenarios = {label: scenario for label, scenario, _ in evaluation_sets(test_starts)}
    rows, late_finishes = [], []
    paths: dict[tuple[str, str], list[World]] = {}
    for part in parts:
        rows += part["rows"]
        late_finishes += [LateFinish(**record) for record in part["late_finishes"]]
        for row, (test_name, start, commands) in zip(part["rows"], part["paths"]):
            scenario = scenarios[test_name]
            paths[(test_name, row["policy"])] = rollout(initial_world(scenario, tuple(start)),
                                                        commands)
    return BehaviourResult(
        rows=rows, paths=paths, train_starts=list(train_starts), test_starts=list(test_starts),
        late_finishes=late_finishes,
        done_log_costs={label: tuple(costs) for label, costs in done_log_costs.items()},
    )


def baseline_policies(demos, feature_set: str, progress: Progress = quiet) -> dict[str, Any]:
    """The policies besides LEARCH: the behaviour-cloning baseline and the demonstrator."""
    from learch.expert.demonstrator import Demonstrator
    from learch.learn.baseline import BehaviourCloning

    progress("fitting the behaviour-cloning baseline")
    return {"behaviour cloning": BehaviourCloning(feature_set).fit(demos),
            "demonstrator": Demonstrator(style="smooth", noise=0.0)}


def held_out_behaviour(models: dict, demos, test_starts: Sequence[Position],
                       train_starts: Sequence[Position], feature_set: str,
                       progress: Progress = quiet) -> BehaviourResult:
    """Figs. 8 and 11: every policy on every test set, against the demonstrator's own figures."""
    policies: dict[str, Any] = {f"LEARCH N={n}": m for n, m in sorted(models.items())}
    policies |= baseline_policies(demos, feature_set, progress)
    parts = [policy_behaviour(label, policy, test_starts, progress)
             for label, policy in policies.items()]
    complex_scenario = load_scenario("complex")
    return behaviour_record(parts, train_starts, test_starts, {
        f"LEARCH N={n}": done_log_costs(m, complex_scenario) for n, m in sorted(models.items())})


def summary_row(policy: str, test: str, episodes: Sequence[Any]) -> dict:
    """Per-episode means of one policy on one test set (a row of ``test_behaviour.csv``)."""
    n = len(episodes)

    def mean(field: str) -> float:
        return sum(float(getattr(e, field)) for e in episodes) / n

    moves = sum(len(e.commands) - e.stops for e in episodes)
    return {
        "policy": policy,
        "test": test,
        "episodes": n,
        "success_rate": mean("success"),
        "collisions": mean("collisions"),
        "stuck_rate": mean("stuck"),
        "direction_changes": mean("direction_changes"),
        "moves": moves / n,
        "ticks": mean("ticks"),
        "failed_near_goal": sum(failed_near_goal(e) for e in episodes),
        "turns_per_move": sum(e.direction_changes for e in episodes) / max(moves, 1),
    }


def late_finish(model, world: World, policy: str = "") -> LateFinish | None:
    """The model's best plan from ``world`` reaches the last waypoint later than another
    candidate could (or not at all while one could): the record, else ``None``."""

    def reach(sequence) -> int | None:
        for k, w in enumerate(rollout(world, sequence)):
            if w.done:
                return k
        return None

    plan = model.plan(world)
    times = [reach(seq) for seq, _ in plan.candidates]
    earliest = min((t for t in times if t is not None), default=None)
    best = reach(plan.commands)
    if earliest is None or (best is not None and best <= earliest):
        return None
    cheapest = min(cost for (_, cost), t in zip(plan.candidates, times) if t == earliest)
    return LateFinish(
        policy=policy, chosen_finish=best, earliest_finish=earliest, chosen_log_cost=plan.log_cost,
        earliest_log_cost=math.log(cheapest) if cheapest > 0 else -math.inf,
    )


def failed_near_goal(episode, radius: int = NEAR_GOAL_RADIUS) -> bool:
    """Failed with only the last waypoint left and the robot within ``radius`` of it."""
    scenario = episode.scenario
    if episode.success or episode.waypoints_reached != len(scenario.waypoints) - 1:
        return False
    x, y = episode.worlds()[-1].robot
    gx, gy = scenario.waypoints[-1]
    return abs(x - gx) + abs(y - gy) <= radius


def done_log_costs(model, scenario: Scenario) -> tuple[float, ...]:
    """The model's log-cost of a finished step at each step 1..N of a plan.

    Once the last waypoint is reached every step carries one constant feature vector (0
    everywhere but ``done = 1``, docs/design.md §3), so its cost depends only on its step index.
    """
    from learch.learn.features import Featurizer

    featurizer = Featurizer(scenario, model.feature_set_)
    vector = np.zeros((1, featurizer.dim), dtype=np.float32)
    vector[0, featurizer.done_dim] = 1
    costmap = model.model_
    return tuple(float(costmap.step_log_costs(vector, n, featurizer.path_dims)[0])
                 for n in range(costmap.n_steps))
