"""The scripted demonstrator (docs/design.md §4): solves every bundled scenario, styles, noise, seeds."""

from __future__ import annotations


import pytest

from learch.expert.astar import search_worlds
from learch.expert.costs import INF, NO_DIRECTION, STYLE_COSTS
from learch.expert.demonstrator import STYLES, Demonstrator, DemonstratorError
from learch.expert.tables import relaxed_cost_to_go, tick_bounds
from learch.core.world import initial_world, rollout, step, valid_commands

from demonstrator_cases import SCENARIOS, check_episode, demonstrator, direction_changes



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


