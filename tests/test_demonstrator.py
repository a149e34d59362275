"""The scripted demonstrator (docs/design.md §4): solves every bundled scenario, styles, noise, seeds."""

from __future__ import annotations

import hashlib
import json
import zlib
from pathlib import Path

import numpy as np
import pytest

from learch.expert.astar import search_worlds
from learch.expert.costs import (
    COLLISION_COST,
    INF,
    NO_DIRECTION,
    STOP,
    STYLE_COSTS,
    headings,
    split_value,
    tick_cost,
    tick_value,
)
from learch.expert.demonstrator import STYLES, Demonstrator, DemonstratorError
from learch.expert.spacetime import SpaceTimeTable
from learch.expert.tables import ScenarioTables, relaxed_cost_to_go, tick_bounds
from learch.core.scenario import bundled_names, load_scenario, parse_scenario
from learch.core.world import (
    COMMANDS,
    DELTAS,
    DIRECTION_OF,
    initial_world,
    rollout,
    step,
    valid_commands,
)

SCENARIOS = {name: load_scenario(name) for name in bundled_names()}
_DEMONSTRATORS: dict[str, Demonstrator] = {}


def demonstrator(style: str, noise: float = 0.0) -> Demonstrator:
    """One demonstrator per style for the whole module, so its tables are built once."""
    if style not in _DEMONSTRATORS:
        _DEMONSTRATORS[style] = Demonstrator(style)
    base = _DEMONSTRATORS[style]
    return base if noise == 0 else base.with_noise(noise)


def direction_changes(commands) -> int:
    moves = [c for c in commands if c != "stop"]
    return sum(a != b for a, b in zip(moves, moves[1:]))


def check_episode(demo, scenario):
    worlds = demo.worlds()
    final = worlds[-1]
    assert final.done, f"{scenario.name}: did not reach every waypoint"
    assert len(demo.commands) <= scenario.horizon
    assert not any(w.done for w in worlds[:-1]), "commands continue after the last waypoint"
    for before, command in zip(worlds, demo.commands):
        assert command in valid_commands(before)
    return final


def test_bundled_scenarios_exist():
    assert len(SCENARIOS) >= 7


@pytest.mark.parametrize("style", STYLES)
@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_solves_every_bundled_scenario_from_every_start(name, style):
    scenario = SCENARIOS[name]
    expert = demonstrator(style)
    for start in scenario.starts:
        demo = expert.demonstrate(scenario, start=start, seed=0)
        final = check_episode(demo, scenario)
        # Every bundled scenario can be solved without a collision from each of its starts.
        assert final.collisions == 0, f"{name} from {start}: {final.collisions} collisions"
        assert demo.source == f"expert:{style}" and demo.seed == 0 and demo.start == start


@pytest.mark.parametrize("style", STYLES)
@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_noisy_demonstrator_still_succeeds_safely(name, style):
    scenario = SCENARIOS[name]
    demo = demonstrator(style, noise=0.2).demonstrate(scenario, seed=5)
    final = check_episode(demo, scenario)
    assert final.collisions == 0


def test_noise_changes_commands_but_never_collides():
    scenario = SCENARIOS["complex"]
    clean = demonstrator("smooth").demonstrate(scenario, start=scenario.starts[0], seed=3)
    noisy = demonstrator("smooth", noise=0.5).demonstrate(scenario, start=scenario.starts[0],
                                                          seed=3)
    assert noisy.commands != clean.commands
    worlds = noisy.worlds()
    assert all(w.collisions == 0 for w in worlds)
    assert worlds[-1].done


def test_full_noise_takes_a_different_safe_command_whenever_one_exists():
    scenario = SCENARIOS["smooth-turn"]
    expert = demonstrator("smooth")
    demo = demonstrator("smooth", noise=1.0).demonstrate(scenario, start=scenario.starts[0])
    worlds = demo.worlds()
    assert worlds[-1].done and worlds[-1].collisions == 0
    # At tick 0 the noisy demonstrator must not take the noise-free plan's first command.
    assert demo.commands[0] != expert.plan(worlds[0]).commands[0]


def test_same_seed_same_demonstration():
    scenario = SCENARIOS["complex"]
    expert = demonstrator("lining", noise=0.3)
    a = expert.demonstrate(scenario, seed=11, created="2020-01-01T00:00:00+00:00")
    b = expert.demonstrate(scenario, seed=11, created="2020-01-01T00:00:00+00:00")
    assert a == b
    assert [w.key() for w in a.worlds()] == [w.key() for w in b.worlds()]


def test_different_seeds_differ_on_a_scenario_with_several_starts():
    scenario = SCENARIOS["simple-dynamic"]
    assert len(scenario.starts) > 1
    demos = [demonstrator("smooth").demonstrate(scenario, seed=seed) for seed in range(8)]
    assert len({d.start for d in demos}) > 1
    assert len({d.commands for d in demos}) > 1
    assert all(d.start in scenario.starts for d in demos)


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_smooth_turns_no_more_than_direct(name):
    scenario = SCENARIOS[name]
    for start in scenario.starts:
        smooth = demonstrator("smooth").demonstrate(scenario, start=start)
        direct = demonstrator("direct").demonstrate(scenario, start=start)
        assert direction_changes(smooth.commands) <= direction_changes(direct.commands)
        assert len(direct) <= len(smooth)  # direct is fewest ticks


def test_smooth_turns_fewer_than_direct_somewhere():
    total = {
        style: sum(
            direction_changes(demonstrator(style).demonstrate(s, start=start).commands)
            for s in SCENARIOS.values() for start in s.starts
        )
        for style in ("smooth", "direct")
    }
    assert total["smooth"] < total["direct"]


def test_smooth_turn_scenario_turns_once():
    scenario = SCENARIOS["smooth-turn"]
    for start in scenario.starts:
        demo = demonstrator("smooth").demonstrate(scenario, start=start)
        assert direction_changes(demo.commands) <= 1


def test_lining_follows_rather_than_bypassing_on_gateway_yield():
    """Lining joins the mid line (the gate's column) no later than smooth does."""
    scenario = SCENARIOS["gateway-yield"]
    gate_x = 2

    def joins(demo):
        return next(w.tick for w in demo.worlds() if w.robot[0] == gate_x)

    later = 0
    for start in scenario.starts:
        smooth = demonstrator("smooth").demonstrate(scenario, start=start)
        lining = demonstrator("lining").demonstrate(scenario, start=start)
        assert joins(lining) <= joins(smooth)
        later += joins(lining) < joins(smooth)
    assert later > 0


@pytest.mark.parametrize("style", STYLES)
@pytest.mark.parametrize("name", ["simple-dynamic", "gateway-cut-in", "smooth-turn", "trap"])
def test_space_time_table_agrees_with_search_over_worlds(name, style):
    """The table (robot-independent agents) and A* over full worlds find the same plan."""
    scenario = SCENARIOS[name]
    tables = demonstrator(style)._tables_for(scenario)
    assert tables.independent
    for start in scenario.starts:
        world = initial_world(scenario, start)
        table_plan = demonstrator(style).plan(world)
        search_plan = search_worlds(tables, world, NO_DIRECTION)
        assert (table_plan.commands, table_plan.collisions, table_plan.cost) == (
            search_plan.commands, search_plan.collisions, search_plan.cost)


def test_direct_ties_go_to_the_command_order(open_room):
    # Every monotone path is shortest; the command order prefers "up" first.
    demo = demonstrator("direct").demonstrate(open_room)
    assert demo.commands == ("up",) * 4 + ("right",) * 4


def test_minimises_collisions_when_one_is_unavoidable(scenario_from):
    # A one-lane corridor with an agent coming the other way: a collision cannot be avoided.
    scenario = scenario_from(
        """
        name: head-on
        map: |
          ......
        robot: [0, 0]
        waypoints: [[5, 0]]
        horizon: 12
        agents:
          - start: [4, 0]
            motion: {type: script, moves: LLLLSSSSSSSS}
        """
    )
    demo = demonstrator("smooth").demonstrate(scenario)
    final = check_episode(demo, scenario)
    assert final.collisions == 1


def test_unsolvable_scenario_is_a_clear_error(scenario_from):
    scenario = scenario_from(
        """
        name: too-far
        map: |
          ........
        robot: [0, 0]
        waypoints: [[7, 0]]
        horizon: 5
        """
    )
    with pytest.raises(DemonstratorError, match=r"test.yaml: no plan .* within the horizon"):
        demonstrator("smooth").demonstrate(scenario)


@pytest.mark.parametrize("kwargs, match", [
    ({"style": "wobbly"}, "style: unknown style 'wobbly'"),
    ({"noise": 1.5}, r"noise: must be a number in \[0, 1\]"),
    ({"noise": -0.1}, r"noise: must be a number in \[0, 1\]"),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(DemonstratorError, match=match):
        Demonstrator(**kwargs)


@pytest.mark.parametrize("name", ["complex", "gateway-yield"])
def test_act_as_a_policy_reproduces_the_demonstration(name):
    scenario = SCENARIOS[name]
    expert = Demonstrator("smooth")
    expert._tables = demonstrator("smooth")._tables
    demo = expert.demonstrate(scenario, start=scenario.starts[0])
    world = initial_world(scenario, scenario.starts[0])
    commands = []
    while not world.done:
        commands.append(expert.act(world))
        world = step(world, commands[-1])
    assert tuple(commands) == demo.commands
    assert expert.act(world) == "stop"


def test_act_recovers_from_worlds_off_its_plan():
    scenario = SCENARIOS["complex"]
    expert = demonstrator("smooth")
    # Drive somewhere else first, then let the demonstrator take over.
    world = rollout(initial_world(scenario, scenario.starts[0]), ["right"] * 4 + ["up"])[-1]
    while not world.over:
        world = step(world, expert.act(world))
    assert world.done and world.collisions == 0


def test_act_without_a_plan_still_gives_a_valid_command():
    scenario = SCENARIOS["trap"]
    world = initial_world(scenario, scenario.starts[0])
    while world.tick < scenario.horizon - 2:
        world = step(world, "stop")
    expert = demonstrator("smooth")
    assert expert.plan(world) is None
    assert expert.act(world) in valid_commands(world)


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_tick_bounds_are_the_relaxed_cost_to_go_of_direct(name):
    """The breadth-first tick bound equals the Dijkstra of the ``direct`` style on every cell,
    also on scenarios without ``down`` (moves are one-way there)."""
    scenario = SCENARIOS[name]
    free = {(x, y) for y in range(scenario.height) for x in range(scenario.width)
            if scenario.is_free((x, y))}
    relaxed = relaxed_cost_to_go(scenario, STYLE_COSTS["direct"], free)
    expected = [[[cell[NO_DIRECTION] for cell in row] for row in level] for level in relaxed]
    assert tick_bounds(scenario) == expected


def test_tick_bounds_follow_the_scenario_commands(scenario_from):
    scenario = scenario_from(
        """
        name: no-down
        map: |
          ...
          .#.
          ...
        robot: [0, 2]
        waypoints: [[2, 0], [0, 0]]
        commands: [up, left, stop, right]
        """
    )
    ticks = tick_bounds(scenario)
    assert ticks[0][2][0] >= INF  # from the top row the bottom row cannot be reached
    assert ticks[0][0][0] == 2 + 2  # right, right to [2, 0], then left, left to [0, 0]
    assert ticks[1][0][2] == 2 and ticks[2][1][1] == 0


# --------------------------------------------------------------------------------------------
# Plans pinned: the demonstrator's output on every bundled scenario, generated open worlds and
# three family worlds, recorded before the planner was rewritten for big worlds.
# ``python tests/test_demonstrator.py --record`` rewrites the fixture (only do that for an
# intended change of the demonstrator's behaviour).

PLANS_FIXTURE = Path(__file__).with_name("demonstrator_plans.json")
PINNED_NOISE_SEEDS = (0, 1, 2)
PINNED_WALKS = 2
BIG_WORLDS = ("open-50-0", "open-100-0")
"""Pinned with fewer cases: the first start, one noise seed, one walk."""


def _digest(value) -> str:
    return hashlib.sha256(json.dumps(value).encode()).hexdigest()[:16]


def _pinned_scenarios(fixture: dict | None = None) -> dict:
    """Bundled scenarios, the generated open 25x25 worlds and the family worlds of the fixture."""
    from learch.repro.scale import load_scale_world

    scenarios = dict(SCENARIOS)
    for seed in range(3):
        scenarios[f"open-25-{seed}"] = load_scale_world(25, seed)
    for name in BIG_WORLDS:
        size, seed = (int(v) for v in name.split("-")[1:])
        scenarios[name] = load_scale_world(size, seed)
    families = (fixture or {}).get("family_worlds") or _family_worlds()
    for name, text in families.items():
        scenarios[name] = parse_scenario(text, source=name)
    return scenarios


def _family_worlds() -> dict[str, str]:
    from learch.repro.families import FAMILIES, generate

    return {f"{family}-0": generate(family, 0, check=False) for family in FAMILIES}


def _demonstration_outcome(expert: Demonstrator, scenario, start, seed: int):
    try:
        demo = expert.demonstrate(scenario, start=start, seed=seed, created="x")
    except DemonstratorError:
        return "no plan"
    return "".join(c[0] for c in demo.commands)


def _walk_outcome(expert: Demonstrator, scenario, walk: int, salt: int) -> list:
    """``plan()`` and ``act()`` along a random walk (random valid commands) from a start."""
    rng = np.random.default_rng([walk, salt])
    world = initial_world(scenario, scenario.starts[walk % len(scenario.starts)])
    stride = max(1, scenario.horizon // 30)
    last_move = None
    outcome = []
    while not world.over:
        if world.tick % stride == 0:
            plan = expert.plan(world, last_move)
            outcome.append(None if plan is None
                           else ["".join(c[0] for c in plan.commands), plan.collisions, plan.cost])
            outcome.append(expert.act(world))
        valid = valid_commands(world)
        command = valid[int(rng.integers(len(valid)))]
        if command != "stop":
            last_move = command
        world = step(world, command)
    return outcome


def pinned_cases(scenarios: dict):
    """``(key, outcome thunk)`` for every pinned case, in a fixed order."""
    for name in sorted(scenarios):
        scenario, salt = scenarios[name], zlib.crc32(name.encode())
        big = name in BIG_WORLDS
        for style in STYLES:
            expert = Demonstrator(style)
            for start in scenario.starts[:1] if big else scenario.starts:
                yield (f"{name}|{style}|0|{list(start)}",
                       lambda e=expert, s=start: _demonstration_outcome(e, scenario, s, 0))
                for seed in PINNED_NOISE_SEEDS[:1] if big else PINNED_NOISE_SEEDS:
                    noisy = expert.with_noise(0.3)
                    yield (f"{name}|{style}|0.3|{list(start)}|{seed}",
                           lambda e=noisy, s=start, r=seed: _demonstration_outcome(e, scenario, s, r))
            walker = Demonstrator(style)
            walker._tables = expert._tables
            for walk in range(1 if big else PINNED_WALKS):
                yield (f"{name}|{style}|walk{walk}",
                       lambda e=walker, w=walk, k=salt: _walk_outcome(e, scenario, w, k))


@pytest.fixture(scope="module")
def pinned():
    fixture = json.loads(PLANS_FIXTURE.read_text())
    return fixture, _pinned_scenarios(fixture)


@pytest.mark.parametrize("name", sorted(json.loads(PLANS_FIXTURE.read_text())["scenario_hashes"]))
def test_plans_are_the_pinned_ones(pinned, name):
    """Demonstrations (styles, noise 0 and 0.3, seeds) and plan()/act() along random walks are
    exactly those recorded before the planner was rewritten for big worlds."""
    fixture, scenarios = pinned
    assert scenarios[name].content_hash == fixture["scenario_hashes"][name], (
        f"{name}: the world is not the pinned one")
    cases = [(key, thunk) for key, thunk in pinned_cases({name: scenarios[name]})]
    assert len(cases) == sum(key.startswith(f"{name}|") for key in fixture["cases"])
    wrong = [key for key, thunk in cases if _digest(thunk()) != fixture["cases"][key]]
    assert not wrong, f"{len(wrong)} of {len(cases)} cases differ, e.g. {wrong[:5]}"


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


WINDOWED_WORLDS = ["complex", "trap", "smooth-turn", "gateway-cut-in", "open-25-0", "random-0"]


@pytest.mark.parametrize("name", WINDOWED_WORLDS)
def test_windowed_tables_give_the_pinned_plans(pinned, name, monkeypatch):
    """The tables big worlds fall back on (from the world asked about, over a short window)
    give the same demonstrations and plans as the whole table on small worlds. The forward
    search big worlds try first is given no states (it stops at once, and the windowed table
    answers every question); tests/test_forward_search.py checks the forward search itself."""
    import learch.expert.demonstrator as demonstrator_module
    import learch.expert.tables as tables_module

    monkeypatch.setattr(tables_module, "FULL_TABLE_STATES", 0)
    monkeypatch.setattr(demonstrator_module, "SEARCH_LIMIT", 1)
    fixture, scenarios = pinned
    wrong = [key for key, thunk in pinned_cases({name: scenarios[name]})
             if _digest(thunk()) != fixture["cases"][key]]
    assert not wrong, f"{len(wrong)} cases differ, e.g. {wrong[:5]}"


def record_fixture() -> None:
    families = _family_worlds()
    scenarios = _pinned_scenarios({"family_worlds": families})
    cases = {key: _digest(thunk()) for key, thunk in pinned_cases(scenarios)}
    hashes = {name: scenarios[name].content_hash for name in sorted(scenarios)}
    PLANS_FIXTURE.write_text(json.dumps(
        {"scenario_hashes": hashes, "family_worlds": families, "cases": cases}, indent=0) + "\n")
    print(f"{len(cases)} cases written to {PLANS_FIXTURE}")


if __name__ == "__main__":
    import sys

    if sys.argv[1:] == ["--record"]:
        record_fixture()
