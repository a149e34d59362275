"""The demonstrator's forward search over the agents' tracks (learch/expert/forward.py) against
the space-time table and A* over whole worlds, its heuristic against the exact relaxed
cost-to-go, and the agents' tracks against stepping whole worlds (docs/design.md §4)."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from learch.core.scenario import bundled_names, load_scenario
from learch.core.world import COMMANDS, agents_depend_on_robot, initial_world, step, valid_commands
from learch.expert.astar import search_worlds
from learch.expert.costs import INF, NO_DIRECTION, STYLE_COSTS
from learch.expert.demonstrator import STYLES, Demonstrator
from learch.expert.forward import KnownPlans, search_tracks
from learch.expert.tables import ScenarioTables, read_plan, relaxed_cost_to_go
from learch.repro.scale import load_scale_world
from learn_strategies import random_worlds

BUNDLED = [load_scenario(name) for name in bundled_names()]


def _independent(scenarios):
    return [s for s in scenarios if not agents_depend_on_robot(s)]


def _outcome(plan):
    return None if plan is None else (plan.commands, plan.collisions, plan.cost)


def _lasts(world, style):
    moved = world.last_command not in (None, "stop") and STYLE_COSTS[style].tracks_direction
    return [NO_DIRECTION] + ([COMMANDS.index(world.last_command)] if moved else [])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(world=random_worlds(), style=st.sampled_from(STYLES))
def test_forward_search_gives_the_tables_plan_on_random_worlds(world, style):
    """From random worlds of random small scenarios (obstacles, missing commands, open edges,
    scripted and ``ahead`` agents, unavoidable collisions): the plan, its collisions and its
    cost are the space-time table's, and A* over whole worlds agrees."""
    assume(not agents_depend_on_robot(world.scenario) and not world.done)
    tables = ScenarioTables(world.scenario, STYLE_COSTS[style])
    assert tables.full
    for last in _lasts(world, style):
        forward = _outcome(search_tracks(tables, world, last))
        assert forward == _outcome(read_plan(tables, world, last))
        assert forward == _outcome(search_worlds(tables, world, last))


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(world=random_worlds())
def test_agent_tracks_are_the_stepped_worlds(world):
    """The tracks replayed without stepping whole worlds are the agents' cells of
    :func:`learch.core.world.step` (a robot standing still) at every tick of the horizon."""
    scenario = world.scenario
    assume(not agents_depend_on_robot(scenario))
    tables = ScenarioTables(scenario, STYLE_COSTS["lining"])
    tables.agents.extend(scenario.horizon)
    stepped = initial_world(scenario, scenario.starts[0])
    for t in range(scenario.horizon):
        stepped = step(stepped, "stop")
        assert tables.agents.positions[t + 1] == tuple(a.position for a in stepped.agents), t


@pytest.mark.parametrize("scenario", _independent(BUNDLED) + [load_scale_world(40)],
                         ids=lambda s: s.name)
def test_agent_tracks_are_the_stepped_worlds_on_bundled_and_generated_worlds(scenario):
    tables = ScenarioTables(scenario, STYLE_COSTS["smooth"])
    tables.agents.extend(scenario.horizon)
    stepped = initial_world(scenario, scenario.starts[0])
    for t in range(scenario.horizon):
        stepped = step(stepped, "stop")
        assert tables.agents.positions[t + 1] == tuple(a.position for a in stepped.agents), t


def _heuristic_and_relaxed(scenario, style):
    tables = ScenarioTables(scenario, STYLE_COSTS[style])
    relaxed = relaxed_cost_to_go(scenario, tables.costs, tables.free)
    for k in range(len(scenario.waypoints)):
        for x, y in sorted(tables.free):
            if (x, y) == scenario.waypoints[k]:
                continue  # no world stands on its active waypoint but a start
            for d in range(5):
                yield tables.heuristic(k, x, y, d), relaxed[k][y][x][d]


@pytest.mark.parametrize("style", STYLES)
@pytest.mark.parametrize("scenario", BUNDLED, ids=lambda s: s.name)
def test_heuristic_never_exceeds_the_relaxed_cost_to_go(scenario, style):
    """Admissible: at most the exact style cost-to-go without agents and horizon."""
    pairs = list(_heuristic_and_relaxed(scenario, style))
    assert all(h <= exact for h, exact in pairs)
    assert any(h == exact < INF for h, exact in pairs)


@pytest.mark.parametrize("style", STYLES)
def test_heuristic_is_the_relaxed_cost_to_go_on_an_open_world(style):
    """Without obstacles and with every command the bound is exact: a leg's turns are those of
    the best order of its directions, whatever the agents."""
    pairs = list(_heuristic_and_relaxed(load_scale_world(12), style))
    assert [h for h, _ in pairs] == [exact for _, exact in pairs]


def test_big_worlds_search_forward_and_small_ones_read_the_table():
    small, big = load_scenario("complex"), load_scale_world(50)
    expert = Demonstrator("smooth")
    assert expert._reads_table(expert._tables_for(small))
    assert not expert._reads_table(expert._tables_for(big))
    plan = expert.plan(initial_world(big, big.starts[0]))
    assert plan.expanded > 0 and plan.collisions == 0  # found by the forward search


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(world=random_worlds(), style=st.sampled_from(STYLES), data=st.data())
def test_known_plans_leave_the_plan_unchanged(world, style, data):
    """With the states of earlier optimal plans known (KnownPlans), the search from the same
    world and from the worlds after each other command still gives the table's plan, and the
    known states are reused (the replan from the same world pops the start and then the plan)."""
    assume(not agents_depend_on_robot(world.scenario) and not world.done)
    tables = ScenarioTables(world.scenario, STYLE_COSTS[style])
    last = data.draw(st.sampled_from(_lasts(world, style)))
    first = search_tracks(tables, world, last)
    assume(first is not None)
    known = KnownPlans()
    known.add(tables, world, last, first)
    again = search_tracks(tables, world, last, known=known)
    assert _outcome(again) == _outcome(first) and again.expanded == 2  # the start, the plan
    track = STYLE_COSTS[style].tracks_direction
    for command in valid_commands(world):
        after = step(world, command)
        if after.done:
            continue
        nd = last if command == "stop" else (COMMANDS.index(command) if track else NO_DIRECTION)
        plan = search_tracks(tables, after, nd, known=known)
        assert _outcome(plan) == _outcome(read_plan(tables, after, nd))
        if plan is not None:
            known.add(tables, after, nd, plan)
