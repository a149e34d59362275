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


def _plan(world, commands, costs):
    return plan_overlay(world, commands, costs)


def test_the_panel_lists_the_costs_of_the_plans_shown_at_the_tick_shown():
    from learch.core.world import step
    from learch_app.frames import Picture, Track, plans_panel

    worlds = (initial_world(load_scenario("trap")),)
    worlds += (step(worlds[0], "stop"),)
    early = _plan(worlds[0], ("stop",), {"stop": 0.25, "right": 1.5})
    late = _plan(worlds[1], ("right",), {"stop": 2.0, "right": 0.5})
    picture = Picture((Track("LEARCH N=1", worlds, (early, late), ""),
                       Track("LEARCH N=5", worlds, (early, None), ""),
                       Track("Demonstrate", worlds, (), "")), 1)
    panel = plans_panel(picture)
    assert "- LEARCH N=1 plans right; first-command costs: stop 2 · **right 0.5**" in panel
    assert "- LEARCH N=5: no plan" in panel
    assert "Demonstrate" not in panel and "0.25" not in panel  # tick 1's plans only
    assert plans_panel(None) == ""


def _dark_pixels(layer) -> int:
    """Opaque pixels darker than any bar (the labels' text; bars are light with white edges)."""
    return int(((layer[..., 3] > 0) & (layer[..., :3].max(axis=-1) < 100)).sum())


def test_the_scene_s_cost_layer_carries_bars_but_no_labels():
    from learch.render import marks as mk
    from learch.render import overlays as ov

    world = initial_world(load_scenario("simple-dynamic"))
    plan = _plan(world, ("up",), {"stop": 0.25, "up": 0.1, "right": 1.5})
    for cell in (40, 60):  # 11-px labels were drawn at 40, 16-px at 60
        layer = mk.layer_of("costs", mk.world_marks(world, cell=cell, plan=plan)).paint()
        assert int((layer[..., 3] > 0).sum()) > 0  # the bars
        assert _dark_pixels(layer) == 0
        layout = mk.img.layout_for(3, 8, cell, 0)
        around = mk._cells_around(layout, plan.world.robot, 2)
        labelled = mk._paint(layout, around, lambda d, s: ov.draw_costs(d, s, plan))
        assert _dark_pixels(labelled) > 20  # the measure sees labels where they are drawn


def test_exports_write_cost_labels_only_when_readable(monkeypatch):
    import functools

    import numpy as np

    from learch.render import overlays as ov
    from learch.render.image import render_world

    world = initial_world(load_scenario("simple-dynamic"))
    plan = _plan(world, ("up",), {"stop": 0.25, "up": 0.1, "right": 1.5})
    drawn = {cell: render_world(world, plan=plan, cell=cell) for cell in (30, 40)}
    monkeypatch.setattr(ov, "draw_costs", functools.partial(ov.draw_costs, labels=False))
    bare = {cell: render_world(world, plan=plan, cell=cell) for cell in (30, 40)}
    assert np.array_equal(drawn[30], bare[30])  # 8-px labels: not drawn
    assert not np.array_equal(drawn[40], bare[40])  # 11-px labels: drawn
