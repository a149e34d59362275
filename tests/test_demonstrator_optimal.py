"""The demonstrator's plans are optimal (docs/design.md §4), against a brute force over every command
sequence of small worlds that shares none of the planners' code."""

from __future__ import annotations


import pytest

from learch.expert.costs import (
    COLLISION_COST,
    NO_DIRECTION,
    STOP,
    STYLE_COSTS,
    headings,
    split_value,
    tick_cost,
    tick_value,
)
from learch.expert.demonstrator import STYLES, Demonstrator
from learch.core.world import COMMANDS, initial_world, step, valid_commands

from demonstrator_cases import demonstrator


# --------------------------------------------------------------------------------------------
# Optimality against a brute force that shares none of the planners' code: every sequence of
# valid commands, stepped with the world model (learch.core.world.step gives the agents and the
# collisions), each tick scored with the one cost formula (learch.expert.costs.tick_cost and
# tick_value; its numbers are checked by hand in test_the_cost_formula_by_hand). The planners
# (space-time table, windowed table, forward search, A* over worlds) must find the least value
# and, among equal values, the sequence first in command order, tick by tick.


def scored_step(world, command: str, last: int, costs) -> tuple:
    """``(world after, value of the tick, last moving direction after)``: the world model's
    step, its collisions and the cost formula's style cost (:func:`tick_value`)."""
    after = step(world, command)
    move = COMMANDS.index(command)
    before = tuple(a.position for a in world.agents)
    positions = tuple(a.position for a in after.agents)
    value = tick_value(after.collisions - world.collisions, tick_cost(
        costs, last, move, world.robot, after.robot, before, positions,
        headings(world.scenario, before, positions)))
    return after, value, last if move == STOP else move


def brute_force(world, last: int, costs, memo: dict | None = None
                ) -> tuple[int, tuple[str, ...]] | None:
    """``(value, commands)`` of the best finishing sequence from ``world`` after last moving
    ``last`` (a command index, ``NO_DIRECTION`` for none), ties to the first in command order;
    ``None`` if no sequence reaches every waypoint within the horizon. Tries every command at
    every tick; ``memo`` remembers the answer per (world, last direction), which decide it."""
    memo = {} if memo is None else memo
    key = (world.key(), last)
    if key in memo:
        return memo[key]
    if world.done:
        return 0, ()
    if world.over:
        return None
    best = None
    for command in sorted(valid_commands(world), key=COMMANDS.index):
        after, value, after_last = scored_step(world, command, last, costs)
        rest = brute_force(after, after_last, costs, memo)
        if rest is not None and (best is None or value + rest[0] < best[0]):
            best = (value + rest[0], (command,) + rest[1])
    memo[key] = best
    return best


def sequence_value(world, last: int, costs, commands) -> int:
    """The value of ``commands`` from ``world`` as the brute force scores them; they must be
    valid and end at the last waypoint."""
    total = 0
    for command in commands:
        assert not world.done and command in valid_commands(world)
        world, value, last = scored_step(world, command, last, costs)
        total += value
    assert world.done
    return total


SMALL_WORLDS = {
    # A wall to go around, a scripted agent crossing the way, two waypoints.
    "crossing": """
        name: crossing
        map: |
          ....
          .#..
          ....
        robot: [0, 0]
        waypoints: [[3, 2], [3, 0]]
        horizon: 8
        agents:
          - start: [2, 0]
            motion: {type: script, moves: UUSDDLR}
        """,
    # Two lanes and an agent heading right in the upper one (lining's beside and overtake).
    "lanes": """
        name: lanes
        map: |
          .....
          .....
        robot: [0, 0]
        waypoints: [[4, 0]]
        horizon: 7
        agents:
          - start: [1, 1]
            motion: {type: ahead, direction: right, period: 2}
        """,
    # A head-on agent in a corridor with one passing place: step into the bay, or collide.
    "bay": """
        name: bay
        map: |
          #.##
          ....
        robot: [0, 0]
        waypoints: [[3, 0]]
        horizon: 7
        agents:
          - start: [3, 0]
            motion: {type: script, moves: LLLSSSS}
        """,
    # An agent that yields to the robot (A* over whole worlds).
    "yielding": """
        name: yielding
        map: |
          ....
          ....
        robot: [0, 0]
        waypoints: [[3, 1]]
        horizon: 6
        agents:
          - start: [2, 0]
            motion: {type: ahead, direction: up, period: 1, yields: true, respawn: true}
        """,
}


def _small(scenario_from, name):
    return scenario_from(SMALL_WORLDS[name])


def _worlds_to_plan(scenario):
    """Every free start cell no agent starts on, at tick 0, and the worlds after one and two
    stops from the first start."""
    agents = {spec.start for spec in scenario.agents}
    for y in range(scenario.height):
        for x in range(scenario.width):
            if scenario.is_free((x, y)) and (x, y) not in agents \
                    and (x, y) not in scenario.waypoints:
                yield initial_world(scenario, (x, y))
    world = initial_world(scenario)
    for _ in range(2):
        world = step(world, "stop")
        yield world


@pytest.mark.parametrize("planner", ["table", "windowed", "forward"])
@pytest.mark.parametrize("style", STYLES)
@pytest.mark.parametrize("name", ["crossing", "lanes", "bay", "yielding"])
def test_plans_are_the_brute_force_optimum(scenario_from, monkeypatch, name, style, planner):
    import learch.expert.demonstrator as demonstrator_module
    import learch.expert.tables as tables_module

    scenario = _small(scenario_from, name)
    if planner == "windowed":  # the table from the world asked about, over a short window
        monkeypatch.setattr(tables_module, "FULL_TABLE_STATES", 0)
        monkeypatch.setattr(demonstrator_module, "SEARCH_LIMIT", 1)
    elif planner == "forward":  # the forward search of big worlds
        monkeypatch.setattr(tables_module, "FULL_TABLE_STATES", 0)
    expert = Demonstrator(style)
    costs = STYLE_COSTS[style]
    checked, memo = 0, {}
    for world in _worlds_to_plan(scenario):
        for last_direction in (None, "up", "right", "left"):
            last = expert._last_index(last_direction)
            expected = brute_force(world, last, costs, memo)
            plan = expert.plan(world, last_direction)
            if expected is None:
                assert plan is None
                continue
            value, commands = expected
            assert plan is not None, f"{name} {style}: no plan from {world.robot}"
            assert (plan.collisions, plan.cost) == split_value(value), (
                f"{name} {style} from {world.robot} at {world.tick} after {last_direction}: "
                f"plan {plan.commands} ({plan.collisions}, {plan.cost}), best {commands} "
                f"{split_value(value)}")
            assert plan.commands == commands
            assert sequence_value(world, last, costs, plan.commands) == value
            checked += 1
    assert checked > 10


def test_the_small_worlds_exercise_every_term(scenario_from):
    """The brute force's worlds hold what the formula prices: turns, an unavoidable collision,
    lining's penalties, an agent that yields."""
    crossing = brute_force(initial_world(_small(scenario_from, "crossing")), NO_DIRECTION,
                           STYLE_COSTS["smooth"])
    assert any(a != b for a, b in zip(crossing[1], crossing[1][1:]) if "stop" not in (a, b))
    bay = _small(scenario_from, "bay")
    smooth = brute_force(initial_world(bay), NO_DIRECTION, STYLE_COSTS["smooth"])
    assert split_value(smooth[0])[0] == 0 and "up" in smooth[1]  # steps into the bay
    late = brute_force(step(initial_world(bay), "stop"), NO_DIRECTION, STYLE_COSTS["smooth"])
    assert split_value(late[0])[0] == 1  # one tick late, the collision cannot be avoided
    lanes = _small(scenario_from, "lanes")
    lining = brute_force(initial_world(lanes), NO_DIRECTION, STYLE_COSTS["lining"])
    direct = brute_force(initial_world(lanes), NO_DIRECTION, STYLE_COSTS["direct"])
    assert lining[1] != direct[1]  # lining prices the agent in the next lane
    yielding = _small(scenario_from, "yielding")
    assert not tables_for_style(yielding, "smooth").independent


def tables_for_style(scenario, style):
    return Demonstrator(style)._tables_for(scenario)


def test_the_cost_formula_by_hand():
    """docs/design.md §4's numbers, one tick at a time (no agents unless said)."""
    up, left, right, down = (COMMANDS.index(c) for c in ("up", "left", "right", "down"))
    smooth, direct, lining = STYLE_COSTS["smooth"], STYLE_COSTS["direct"], STYLE_COSTS["lining"]
    alone = ((0, 0), (0, 1), (), (), ())
    assert tick_cost(smooth, NO_DIRECTION, up, *alone) == 1
    assert tick_cost(smooth, up, up, *alone) == 1
    assert tick_cost(smooth, up, right, *alone) == 1 + 6
    assert tick_cost(smooth, up, down, *alone) == 1 + 10
    assert tick_cost(smooth, up, STOP, *alone) == 1 + 1
    assert [tick_cost(direct, up, m, *alone) for m in (up, left, STOP, right, down)] == [1] * 5
    # lining: an agent heading right in the lane above, level with the robot after its move
    # (beside, 2) ...
    assert tick_cost(lining, right, right, (1, 0), (2, 0), ((2, 1),), ((2, 1),), (right,)) \
        == 1 + 2
    assert tick_cost(lining, right, right, (1, 0), (2, 0), ((1, 1),), ((2, 1),), (right,)) \
        == 1 + 2
    # ... one the robot passes (overtake, 6), and one heading the other way (nothing) ...
    assert tick_cost(lining, right, right, (2, 0), (3, 0), ((2, 1),), ((2, 1),), (right,)) \
        == 1 + 6
    assert tick_cost(lining, right, right, (1, 0), (2, 0), ((2, 1),), ((2, 1),), (left,)) == 1
    # ... and a stop right behind an agent heading the robot's way costs no stop extra.
    assert tick_cost(lining, right, STOP, (1, 0), (1, 0), ((2, 0),), ((2, 0),), (right,)) == 1
    assert tick_cost(lining, right, STOP, (1, 0), (1, 0), ((3, 0),), ((3, 0),), (right,)) == 2
    assert tick_value(2, 17) == 2 * COLLISION_COST + 17
    assert split_value(tick_value(2, 17)) == (2, 17)


