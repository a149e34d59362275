"""The safe-interval search (learch/expert/sipp.py): its value is the forward search's on
random small worlds, and the demonstrator's pinned plans are unchanged when every forward
search is checked against it (docs/design.md §4)."""

from __future__ import annotations

import json

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from learch.core.world import COMMANDS, agents_depend_on_robot
from learch.expert.costs import NO_DIRECTION, STYLE_COSTS
from learch.expert.forward import search_tracks
from learch.expert.demonstrator import STYLES
from learch.expert.sipp import NotHandled, interval_value, occupancy, search_intervals
from learch.expert.tables import ScenarioTables
from learn_strategies import random_worlds

from test_demonstrator_plans import PLANS_FIXTURE, _digest, pinned_cases, _pinned_scenarios


def _lasts(world, style):
    moved = world.last_command not in (None, "stop") and STYLE_COSTS[style].tracks_direction
    return [NO_DIRECTION] + ([COMMANDS.index(world.last_command)] if moved else [])


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(world=random_worlds(), style=st.sampled_from(["smooth", "direct"]))
def test_interval_value_is_the_forward_searchs(world, style):
    """On random small worlds (obstacles, missing commands, scripted and ``ahead`` agents,
    unavoidable collisions): a value exactly when the forward search's plan is collision-free,
    and then its cost."""
    assume(not agents_depend_on_robot(world.scenario) and not world.done)
    tables = ScenarioTables(world.scenario, STYLE_COSTS[style])
    for last in _lasts(world, style):
        plan = search_tracks(tables, world, last)
        value = interval_value(tables, world, last)
        if plan is None or plan.collisions:
            assert value is None
        else:
            assert value == plan.cost


def test_lining_is_not_handled():
    from learch.repro.scale import load_scale_world
    from learch.core.world import initial_world

    scenario = load_scale_world(25, 0)
    tables = ScenarioTables(scenario, STYLE_COSTS["lining"])
    with pytest.raises(NotHandled):
        interval_value(tables, initial_world(scenario, scenario.starts[0]), NO_DIRECTION)


def test_occupancy_is_the_tracks():
    """Extended in two steps, the occupancy holds every tick an agent is in a cell, once."""
    from learch.repro.scale import load_scale_world

    scenario = load_scale_world(25, 1)
    tables = ScenarioTables(scenario, STYLE_COSTS["smooth"])
    known = occupancy(tables)
    known.ensure(37)
    known.ensure(scenario.horizon + 5)
    assert known.upto == scenario.horizon
    positions = tables.agents.positions
    expected: dict = {}
    for t in range(1, scenario.horizon + 1):
        for cell in sorted(set(positions[t])):
            expected.setdefault(cell, []).append(t)
    assert known.cells == expected


# `complex` passes too (checked when the search was written and on 24 December 2026) but takes
# about 6 minutes through the forward search alone; the demonstrator does not use the interval
# search, so the suite keeps the smaller worlds.
FORWARD_WORLDS = ["trap", "smooth-turn", "gateway-cut-in", "open-25-0", "open-50-0"]


@pytest.mark.parametrize("name", FORWARD_WORLDS)
def test_pinned_plans_through_the_interval_search(name, monkeypatch):
    """The demonstrator (small worlds forced onto the forward search) with the interval search
    first and the forward search where it gives no plan: the pinned plans are unchanged, and
    on every question the interval value is the plan's value when the plan is collision-free
    (none when it collides)."""
    import learch.expert.demonstrator as demonstrator_module
    import learch.expert.tables as tables_module

    asked, answered = [], []

    def checked(tables, world, last, limit=None, known=None):
        plan = search_intervals(tables, world, last, limit=limit, known=known)
        answered.append(plan is not None)
        if plan is None:
            plan = search_tracks(tables, world, last, limit=limit, known=known)
        if not tables.costs.agent_terms and plan is not None:
            value = interval_value(tables, world, last)
            asked.append((value, plan.collisions, plan.cost))
        return plan

    monkeypatch.setattr(tables_module, "FULL_TABLE_STATES", 0)
    monkeypatch.setattr(demonstrator_module, "search_tracks", checked)
    fixture = json.loads(PLANS_FIXTURE.read_text())
    scenarios = _pinned_scenarios(fixture)
    wrong = [key for key, thunk in pinned_cases({name: scenarios[name]})
             if _digest(thunk()) != fixture["cases"][key]]
    assert any(answered)
    assert not wrong, f"{len(wrong)} cases differ, e.g. {wrong[:5]}"
    bad = [a for a in asked if a[0] != (a[2] if a[1] == 0 else None)]
    assert not bad, f"{len(bad)} of {len(asked)} values differ, e.g. {bad[:3]}"


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(world=random_worlds(), style=st.sampled_from(STYLES))
def test_interval_plan_is_the_forward_searchs(world, style):
    """On random small worlds: :func:`search_intervals` gives the forward search's plan
    (commands, cost) whenever that plan is collision-free, and ``None`` otherwise (and for
    ``lining``, which it leaves to the forward search)."""
    assume(not agents_depend_on_robot(world.scenario) and not world.done)
    tables = ScenarioTables(world.scenario, STYLE_COSTS[style])
    for last in _lasts(world, style):
        plan = search_tracks(tables, world, last)
        found = search_intervals(tables, world, last)
        if plan is None or plan.collisions or style == "lining":
            assert found is None
        else:
            assert (found.commands, found.collisions, found.cost) == (
                plan.commands, plan.collisions, plan.cost)


@pytest.mark.parametrize("noise", [0.0, 0.1])
def test_the_interval_demonstrator_makes_the_forward_demonstrators_demonstrations(noise):
    from learch.expert.demonstrator import Demonstrator
    from learch.repro.scale import load_scale_world

    scenario = load_scale_world(50, 0, 25)
    for seed, start in enumerate(scenario.starts[:2]):
        made = [Demonstrator("smooth", noise, search=search).demonstrate(
            scenario, start=start, seed=seed, created="x") for search in ("forward", "intervals")]
        assert made[0] == made[1]


def test_an_unknown_search_is_refused_naming_the_field():
    from learch.expert.demonstrator import Demonstrator, DemonstratorError

    with pytest.raises(DemonstratorError, match="search: unknown search 'sipp'"):
        Demonstrator(search="sipp")
