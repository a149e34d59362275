"""Plan costs listed in the panel (learch_app.text.plan_costs): every first command's cost in
numbers big enough to read, the chosen one in bold (the scene's labels are about 7 pixels)."""

from __future__ import annotations

from learch.core.scenario import load_scenario
from learch.core.world import initial_world
from learch.render.overlays import plan_overlay
from learch_app import text


def test_every_first_command_cost_is_listed_and_the_chosen_one_is_bold():
    world = initial_world(load_scenario("trap"))
    plan = plan_overlay(world, ("stop", "stop"), {"stop": 0.25, "right": 1.5, "left": 0.75})
    line = text.plan_costs("LEARCH N=2", plan)
    assert line.startswith("LEARCH N=2 plans stop, stop")
    assert "**stop 0.25**" in line and "right 1.5" in line and "left 0.75" in line
    assert "**right" not in line
    table = text.plans_table([line, text.plan_costs("LEARCH N=5", None)])
    assert table.count("\n- ") == 2 and "LEARCH N=5: no plan" in table
    assert text.plans_table([]) == ""
