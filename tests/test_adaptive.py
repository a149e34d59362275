"""N chosen online (DESIGN §7): AdaptivePolicy uses the high N while the robot progresses, the
low N after ``patience`` ticks without progress, and resets between episodes."""

from __future__ import annotations

import pytest

import learch
from learch.core.world import initial_world, step
from learch.learn import AdaptivePolicy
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
