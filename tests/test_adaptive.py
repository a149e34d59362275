"""N chosen online (docs/design.md §7): AdaptivePolicy uses the high N while the robot progresses, the
low N (or, with the ``progress`` escape, a committed plan that progresses) after ``patience``
ticks without progress, and resets between episodes."""

from __future__ import annotations

import pytest

import learch
from learch.core.world import initial_world, rollout, step
from learch.evaluation.episodes import rollout_policy
from learch.learn import AdaptivePolicy
from learch.learn.acting import Plan
from learch.learn.adaptive import ESCAPES
from learch.learn.features import Featurizer
from learch.learn.learner import Learch
from learch.learn.model import LogCostmap

FEATURES = "window+control+goal"


class Recording:
    """A stand-in model: records the safety it was asked to act with, always says ``stop``."""

    def __init__(self):
        self.calls = []

    def act(self, world, safety=None):
        self.calls.append((world.tick, safety))
        return "stop"


def policy(patience=3, safety="shield"):
    low, high = Recording(), Recording()
    return AdaptivePolicy({1: low, 5: high}, patience=patience, safety=safety), low, high


def test_high_while_progressing_low_after_patience_ticks_without_progress(open_room):
    adaptive, low, high = policy(patience=3)
    world = initial_world(open_room)
    used = []
    for command in ("right", "right", "stop", "stop", "stop", "stop", "left", "right", "up"):
        adaptive.act(world)
        used.append(adaptive.last_n)
        world = step(world, command)
    # ticks 0-2 new cells or the start; stalls at ticks 3.. (a stop, a stop, ...); left and
    # right go back to visited cells, up enters a new one
    assert used == [5, 5, 5, 5, 5, 1, 1, 1, 1]
    adaptive.act(world)
    assert adaptive.last_n == 5 and adaptive.stall == 0  # (2, 1): a new cell
    assert all(safety == "shield" for _, safety in low.calls + high.calls)
    assert [t for t, _ in low.calls] == [5, 6, 7, 8]


def test_reaching_a_waypoint_is_progress_and_clears_the_visited_cells(scenario_from):
    scenario = scenario_from(
        """
        map: |
          ....
        robot: [0, 0]
        waypoints: [[1, 0], [3, 0]]
        horizon: 30
        """
    )
    adaptive, _, _ = policy(patience=1)
    world = initial_world(scenario)
    adaptive.act(world)
    world = step(world, "right")  # reaches the first waypoint
    adaptive.act(world)
    assert adaptive.stall == 0 and adaptive.last_n == 5
    world = step(world, "left")  # (0, 0) was visited, but before the waypoint became active
    adaptive.act(world)
    assert adaptive.stall == 0 and adaptive.last_n == 5


def test_a_new_episode_resets_the_history(open_room):
    adaptive, _, _ = policy(patience=2)
    world = initial_world(open_room)
    for _ in range(4):
        adaptive.act(world)
        world = step(world, "stop")
    adaptive.act(world)
    assert adaptive.last_n == 1
    adaptive.act(initial_world(open_room))  # tick 0: a new episode
    assert adaptive.last_n == 5 and adaptive.stall == 0
    stalled = world
    adaptive.act(stalled)  # tick 4 after tick 0: not the next tick, a new episode too
    assert adaptive.last_n == 5 and adaptive.stall == 0


def test_it_is_deterministic_and_passes_its_safety_on(open_room):
    d = Featurizer(open_room, FEATURES).dim
    models = {n: Learch.from_costmap(LogCostmap(n, d), FEATURES) for n in (1, 2)}
    runs = []
    for _ in range(2):
        adaptive = AdaptivePolicy(models, low=1, high=2, patience=2)
        world, commands = initial_world(open_room), []
        while not world.over:
            command = adaptive.act(world)
            commands.append((command, adaptive.last_n))
            world = step(world, command)
        runs.append(commands)
    assert runs[0] == runs[1]
    _, low, high = policy(safety=None)
    adaptive = AdaptivePolicy({1: low, 5: high}, safety="off")
    adaptive.act(initial_world(open_room))
    assert high.calls == [(0, "off")]


def test_it_refuses_missing_models_and_bad_settings():
    with pytest.raises(ValueError, match=r"no model for N=5 \(models for N=\[1\]\)"):
        AdaptivePolicy({1: Recording()})
    with pytest.raises(ValueError, match="patience must be an integer of at least 1"):
        AdaptivePolicy({1: Recording(), 5: Recording()}, patience=0)
    with pytest.raises(ValueError, match="unknown safety"):
        AdaptivePolicy({1: Recording(), 5: Recording()}, safety="sometimes")


def test_the_package_face_exports_it():
    assert learch.AdaptivePolicy is AdaptivePolicy
    assert "AdaptivePolicy" in learch.__all__


# --------------------------------------------------------------------------------------------
# The "progress" escape: commit to the cheapest allowed plan that makes progress


class Planning(Recording):
    """A stand-in high model: says ``stop`` and plans from a fixed table of candidates."""

    def __init__(self, candidates, collisions=None):
        super().__init__()
        self.candidates = candidates  # {sequence: cost}
        self.collisions = collisions or {}
        self.plans = []

    def plan(self, world, safety=None):
        self.plans.append((world.tick, safety))
        rows = [(tuple(s.split()), c) for s, c in self.candidates.items()]
        return Plan(commands=rows[0][0], cost=rows[0][1], log_cost=0.0, candidates=tuple(rows),
                    collisions=tuple(self.collisions.get(s, 0) for s in self.candidates),
                    safety=safety)


def escaping(high, patience=2, safety="shield"):
    low = Recording()
    return AdaptivePolicy({1: low, 5: high}, patience=patience, safety=safety,
                          escape="progress"), low


def stall(adaptive, world, ticks):
    """Let ``adaptive`` see ``ticks`` worlds in which the robot stands still."""
    for _ in range(ticks):
        assert adaptive.act(world) == "stop"
        world = step(world, "stop")
    return world


def test_progress_escape_commits_to_the_cheapest_collision_free_plan_up_to_its_progress(open_room):
    # From (0, 0) to the waypoint (4, 4): "up up" comes closer at its first step but collides;
    # "stop right" comes closer at its second step; "stop stop" never progresses.
    high = Planning({"up up": 0.1, "stop right": 0.5, "stop stop": 0.01, "right up": 0.9},
                    collisions={"up up": 1})
    adaptive, low = escaping(high, patience=2)
    world = stall(adaptive, initial_world(open_room), 2)  # ticks 0, 1: no stall yet at tick 1
    assert adaptive.stall == 1 and high.plans == []
    commands = []
    for _ in range(2):
        commands.append(adaptive.act(world))
        assert adaptive.last_n == 5
        world = step(world, commands[-1])
    assert commands == ["stop", "right"]  # executed to its progress, not re-planned
    assert high.plans == [(2, "shield")] and low.calls == []
    assert not adaptive.committed
    adaptive.act(world)  # (1, 0): a new cell, so the high model acts again
    assert adaptive.stall == 0 and adaptive.last_n == 5 and high.calls[-1] == (4, "shield")


def test_progress_escape_prefers_coming_closer_to_entering_a_fresh_cell(open_room):
    start = initial_world(open_room)
    world = step(start, "up")  # (0, 1) visited; best distance so far 7
    world = step(world, "down")  # back at (0, 0): no progress
    # "left"/"down" are off the map for a real plan, but the stand-in lists what it likes:
    # "up up" enters (0, 2) (closer: 6 < 7); "right" enters (1, 0) (fresh, not closer: 7).
    high = Planning({"right": 0.1, "up up": 0.8})
    adaptive, _ = escaping(high, patience=1)
    adaptive.act(start)
    adaptive.act(step(start, "up"))
    assert adaptive.act(world) == "up" and adaptive.committed == ("up",)
    high = Planning({"up": 0.5, "right": 0.1})  # "up" enters (0, 1): visited, not closer
    adaptive, _ = escaping(high, patience=1)
    adaptive.act(start)
    adaptive.act(step(start, "up"))
    assert adaptive.act(world) == "right"  # (1, 0): fresh, so the fresh tier acts


def test_progress_escape_without_a_progressing_plan_lets_the_low_horizon_act(open_room):
    high = Planning({"stop": 0.1, "stop stop": 0.2})
    adaptive, low = escaping(high, patience=2)
    world = stall(adaptive, initial_world(open_room), 3)
    assert adaptive.act(world) == "stop" and adaptive.last_n == 1
    assert [t for t, _ in low.calls] == [2, 3] and len(high.plans) == 2


def test_progress_escape_drops_a_commitment_the_world_does_not_follow(open_room):
    high = Planning({"stop right": 0.5})
    adaptive, _ = escaping(high, patience=2)
    world = stall(adaptive, initial_world(open_room), 2)
    assert adaptive.act(world) == "stop" and adaptive.committed == ("right",)
    moved = step(world, "up")  # not where the plan said: (0, 1) instead of (0, 0)
    high.candidates = {"stop": 0.1}
    assert adaptive.act(moved) == "stop"  # (0, 1) is progress: the high model acts again
    assert adaptive.committed == () and adaptive.last_n == 5


def test_progress_escape_drops_a_commitment_that_now_collides(scenario_from):
    # An agent enters (1, 0) at tick 4: "stop right" planned at tick 2 expected none.
    scenario = scenario_from(
        """
        map: |
          .....
          .....
        robot: [0, 0]
        waypoints: [[4, 1]]
        horizon: 30
        agents:
          - {name: a, start: [1, 1], motion: {type: script, moves: SSSD}}
        """
    )
    high = Planning({"stop stop right": 0.5})
    adaptive, _ = escaping(high, patience=2)
    world = stall(adaptive, initial_world(scenario), 2)
    assert adaptive.act(world) == "stop" and adaptive.committed == ("stop", "right")
    # Planned at tick 2 with a collision budget of what the real rollout brings: keep it.
    assert adaptive._budget == rollout(world, ["stop", "stop", "right"])[-1].collisions
    adaptive._budget = 0  # as if the plan had been predicted collision-free
    world = step(world, "stop")
    high.candidates = {"up": 0.1}
    assert adaptive.act(world) == "up"  # the rest collides now: re-decided, a new plan


def test_a_zero_cost_model_freezes_in_a_corner_and_the_progress_escape_frees_it(open_room):
    # A cost that is the same everywhere: ties go to the lexicographic first sequence, so
    # the robot goes up to the wall and then stops for ever (up and left are invalid there).
    d = Featurizer(open_room, FEATURES).dim
    models = {n: Learch.from_costmap(LogCostmap(n, d), FEATURES) for n in (1, 3)}
    results = {}
    for escape in ESCAPES:
        adaptive = AdaptivePolicy(models, low=1, high=3, patience=2, escape=escape)
        episode = rollout_policy(adaptive, open_room, (0, 0))
        results[escape] = episode
    assert not results["low"].success and results["low"].stuck
    assert results["progress"].success and results["progress"].collisions == 0


def test_progress_escape_needs_a_planning_high_model():
    with pytest.raises(ValueError, match="escape 'progress' needs the N=5 model's plan"):
        AdaptivePolicy({1: Recording(), 5: Recording()}, escape="progress")
    with pytest.raises(ValueError, match="unknown escape 'wander'"):
        AdaptivePolicy({1: Recording(), 5: Recording()}, escape="wander")


def test_preview_tells_what_act_will_do_and_changes_nothing(open_room):
    """``preview`` (what the app draws): the N that will act and the commitment it will carry
    out; a rollout that previews before every act is the rollout that does not."""
    d = Featurizer(open_room, FEATURES).dim
    models = {n: Learch.from_costmap(LogCostmap(n, d), FEATURES) for n in (1, 3)}
    plain = rollout_policy(AdaptivePolicy(models, low=1, high=3, patience=2,
                                          escape="progress"), open_room, (0, 0))
    adaptive = AdaptivePolicy(models, low=1, high=3, patience=2, escape="progress")
    world, commands, commitments = initial_world(open_room, (0, 0)), [], 0
    while not world.done and world.tick < open_room.horizon:
        n, committed = adaptive.preview(world)
        command = adaptive.act(world)
        assert adaptive.last_n == n
        if committed:
            commitments += 1
            assert committed[0] == command and adaptive.committed == committed[1:]
        commands.append(command)
        world = step(world, command)
    assert commands == list(plain.commands) and commitments >= 1
