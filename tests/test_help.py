"""The robot asks for help (docs/design.md §8; issue 16, item 3): each reason fires on a small world
made for it, and on no other, with a hand-made cost (approach the waypoint; stop rather than
turn away), at N=1 and N=3, with and without the shield, and inside the adaptive policy."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from learch.core.scenario import parse_scenario
from learch.core.world import initial_world, step
from learch.demos.record import Demonstration
from learch.learn.adaptive import AdaptivePolicy
from learch.learn.features import Featurizer
from learch.learn.learner import Learch
from learch.learn.model import LogCostmap, Round
from learch.teach.help import (HELP_REASONS, HelpMonitor, HelpThresholds, fired,
                               training_features)

FEATURES = "window+control+goal"
THRESHOLDS = HelpThresholds(margin=0.05, novelty=0.15, stall_ticks=3)


def _world(name: str, rows: str, robot, waypoint, agents=(), horizon: int = 12):
    lines = [f"name: {name}", "map: |"] + [f"  {row}" for row in rows.split()]
    lines += [f"robot: {list(robot)}", f"waypoints: [{list(waypoint)}]", f"horizon: {horizon}"]
    if agents:
        lines.append("agents:")
        for i, (start, moves) in enumerate(agents):
            lines += [f"  - name: a{i}", f"    start: {list(start)}",
                      f'    motion: {{type: script, moves: "{moves}"}}']
    return parse_scenario("\n".join(lines) + "\n", source=f"{name}.yaml")


WORLDS = {
    # Against the wall, an agent walks in: staying and passing it both collide.
    "no-safe-plan": (_world("squeeze", ".....", (0, 0), (4, 0), [((1, 0), "LRRR")]), "shield"),
    # An agent stands on the way; the plain argmin walks into it though stopping is safe.
    "predicted-collision": (_world("walk-in", ".....", (0, 0), (4, 0), [((1, 0), "SSSS")]),
                            "off"),
    # The same agent, under the shield: the robot waits for ever.
    "stall": (_world("blocked", ".....", (0, 0), (4, 0), [((1, 0), "S")]), "shield"),
    # The waypoint lies diagonally: up and right cost the same.
    "small-margin": (_world("diagonal", "... ... ...", (0, 0), (2, 2)), "shield"),
    # Free cells above and below, a wall two cells away: unlike every step it learned from.
    "novel": (_world("open", "..... ..... .....", (0, 1), (4, 1)), "shield"),
}


def costmap(scenario, n_steps: int) -> LogCostmap:
    """Per step: approaching the waypoint is cheap, stopping cheaper than turning away."""
    names = Featurizer(scenario, FEATURES).names
    d = len(names)
    picked = [("goal.approach", 0.5, 4.0), ("control.stop", 0.0, 1.0), ("done", 0.5, 8.0)]
    weights = np.array([w for _ in range(n_steps) for _, _, w in picked])
    round_ = Round(
        eta=1.0,
        feature=np.array([n * d + names.index(f) for n in range(n_steps) for f, _, _ in picked]),
        threshold=np.array([t for _ in range(n_steps) for _, t, _ in picked]),
        left=np.ones(len(weights)), right=-np.ones(len(weights)),
        weight=weights / weights.sum())
    return LogCostmap(n_steps, d, (round_,))


def model(n_steps: int, safety: str) -> Learch:
    scenario = WORLDS["stall"][0]
    return Learch.from_costmap(costmap(scenario, n_steps), FEATURES, safety=safety)


def episode(policy, scenario) -> list:
    world, worlds = initial_world(scenario), []
    while not world.over:
        worlds.append(world)
        world = step(world, policy.act(world))
    return worlds


def training(n_steps: int):
    """The step features of each world's own episode but the novel one's (nothing else is
    novel)."""
    demos = []
    for reason, (scenario, safety) in WORLDS.items():
        if reason == "novel":
            continue
        worlds = episode(model(n_steps, safety), scenario)
        commands = tuple(w.last_command for w in worlds[1:]) + (
            model(n_steps, safety).act(worlds[-1]),)
        demos.append(Demonstration(scenario, scenario.starts[0], commands))
    return training_features(model(n_steps, "off"), demos)


def run(monitor, policy, scenario) -> tuple[list, set]:
    """The requests of one episode and every reason that fired at any of its ticks."""
    requests, firing = [], set()
    world = initial_world(scenario)
    while not world.over:
        firing.update(fired(monitor.signals(world), monitor.thresholds))
        request = monitor.check(world)  # the same world: measured once
        if request is not None:
            requests.append(request)
        world = step(world, policy.act(world))
    return requests, firing


@pytest.mark.parametrize("n_steps", [1, 3])
@pytest.mark.parametrize("reason", list(WORLDS))
def test_each_reason_fires_on_its_world_and_no_other_reason_does(reason, n_steps):
    scenario, safety = WORLDS[reason]
    policy = model(n_steps, safety)
    requests, firing = run(HelpMonitor(policy, THRESHOLDS, training(n_steps)), policy, scenario)
    assert firing == {reason}
    assert [r.reason for r in requests] == [reason]  # asked once, when it started to fire


@pytest.mark.parametrize("escape", ["low", "progress"])
@pytest.mark.parametrize("reason", ["no-safe-plan", "stall", "small-margin"])
def test_the_adaptive_policy_asks_for_the_same_reasons(reason, escape):
    scenario, _ = WORLDS[reason]
    policy = AdaptivePolicy({1: model(1, "off"), 3: model(3, "off")}, low=1, high=3,
                            patience=2, safety="shield", escape=escape)
    requests, firing = run(HelpMonitor(policy, THRESHOLDS, training(3)), policy, scenario)
    assert firing == {reason} and [r.reason for r in requests] == [reason]


class Planner:
    """A policy known only by ``act`` and ``plan`` (as the app's shielded model is)."""

    def __init__(self, model):
        self.model = model

    def act(self, world):
        return self.model.act(world, safety="shield")

    def plan(self, world):
        return self.model.plan(world, safety="shield")


class Waiter:
    """A policy that does not plan: it always waits."""

    def act(self, world):
        return "stop"


def test_a_policy_with_a_plan_method_is_watched_through_its_plan():
    scenario, _ = WORLDS["no-safe-plan"]
    policy = Planner(model(1, "off"))
    requests, firing = run(HelpMonitor(policy, THRESHOLDS), policy, scenario)
    assert firing == {"no-safe-plan"}
    assert requests[0].tick == 0 and requests[0].detail == "no collision-free move: take over?"


def test_a_policy_that_does_not_plan_can_only_ask_for_a_stall():
    for reason, (scenario, _) in WORLDS.items():
        requests, firing = run(HelpMonitor(Waiter(), THRESHOLDS), Waiter(), scenario)
        assert firing <= {"stall"}
    assert [r.tick for r in requests] == [THRESHOLDS.stall_ticks]


def test_repeat_asks_at_every_tick_a_reason_fires_and_reset_starts_afresh():
    scenario, safety = WORLDS["stall"]
    policy = model(1, safety)
    monitor = HelpMonitor(policy, THRESHOLDS, repeat=True)
    worlds = episode(policy, scenario)
    ticks = [w.tick for w in worlds if monitor.check(w) is not None]
    assert ticks == list(range(THRESHOLDS.stall_ticks, len(worlds)))
    once = HelpMonitor(policy, THRESHOLDS)
    assert [w.tick for w in worlds if once.check(w) is not None] == [THRESHOLDS.stall_ticks]
    once.reset(worlds[6])  # e.g. after a hand-back: the stall counts from here
    later = [w.tick for w in worlds[7:] if once.check(w) is not None]
    assert later == [6 + THRESHOLDS.stall_ticks]
    assert once.check(worlds[0]) is None  # tick 0: a new episode


def test_thresholds_switch_the_graded_reasons_off():
    off = HelpThresholds(margin=0.0, novelty=math.inf, stall_ticks=10 ** 6)
    for reason in ("stall", "small-margin", "novel"):
        scenario, safety = WORLDS[reason]
        policy = model(1, safety)
        _, firing = run(HelpMonitor(policy, off, training(1)), policy, scenario)
        assert firing == set()
    assert set(HELP_REASONS) == set(WORLDS)


def test_every_candidate_is_written_to_the_csv_in_rank_order():
    import csv
    import io
    import math

    from learch.teach.help import HelpThresholds
    from learch.teach.help_scores import CANDIDATE_COLUMNS, Score, candidates_csv, markdown

    ranked = [(HelpThresholds(0.0, math.inf, 8), Score(10, 9, 10, 9, 500)),
              (HelpThresholds(0.5, 0.35, 10 ** 6), Score(40, 10, 10, 10, 500))]
    rows = list(csv.DictReader(io.StringIO(candidates_csv(ranked))))
    assert tuple(rows[0]) == CANDIDATE_COLUMNS and len(rows) == 2
    assert [r["rank"] for r in rows] == ["1", "2"]
    assert (rows[0]["margin"], rows[0]["novelty"], rows[0]["stall_ticks"]) == ("0", "off", "8")
    assert (rows[1]["novelty"], rows[1]["stall_ticks"], rows[1]["allowed"]) == ("0.35", "off", "0")
    assert rows[0]["allowed"] == "1" and rows[0]["false_per_50"] == "0.1000"
    text = markdown(ranked[0][0], ranked, {}, top=1, csv_name="help_signal_candidates.csv")
    assert "the 1 best of 2; all 2 in [help_signal_candidates.csv](help_signal_candidates.csv)" in text
