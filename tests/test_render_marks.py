"""A world's picture as layers for the live view (learch.render.marks): laid over each other
they show what render_world draws, and a tick changes few of them."""

from __future__ import annotations

import random

import numpy as np
import pytest
from PIL import Image

from learch.core.scenario import load_scenario
from learch.core.world import initial_world, rollout, step, valid_commands
from learch.render import image as render
from learch.render import marks as mk
from learch.render.overlays import CROSS, PLAN_ROBOT, plan_overlay


def compose(marks: mk.Marks) -> np.ndarray:
    """The layers laid over each other as the scene lays them (a reference compositor):
    pictures alpha-blended, lines as rectangles ``width`` wide, dots as discs."""
    width, height = marks.size
    canvas = Image.new("RGB", (width, height), render.BACKGROUND)
    layers = [(mk.depth(s.layer), "sprite", s) for _, s in marks.sprites]
    layers += [(mk.depth(l.layer), "lines", l) for _, l in marks.lines]
    layers += [(mk.depth(d.layer), "dots", d) for _, d in marks.dots]
    ys, xs = np.mgrid[0:height, 0:width] + 0.5
    for _, kind, layer in sorted(layers, key=lambda item: item[0]):
        if kind == "sprite":
            pixels = np.rot90(layer.pixels(), layer.turns)
            picture = Image.fromarray(np.ascontiguousarray(pixels)).convert("RGBA")
            canvas.paste(picture, layer.box[:2], picture)
            continue
        array = np.asarray(canvas).copy()
        if kind == "lines":
            half = layer.width / 2
            for (x0, y0, x1, y1), colour in zip(layer.segments, layer.colours):
                assert x0 == x1 or y0 == y1, "the layers' lines are along the grid"
                across_x = half if x0 == x1 else 0.0
                across_y = half if y0 == y1 else 0.0
                inside = ((xs >= min(x0, x1) - across_x) & (xs <= max(x0, x1) + across_x)
                          & (ys >= min(y0, y1) - across_y) & (ys <= max(y0, y1) + across_y))
                array[inside] = colour
        else:
            for (cx, cy), colour in zip(layer.centres, layer.colours):
                array[(xs - cx) ** 2 + (ys - cy) ** 2 <= (layer.diameter / 2) ** 2] = colour
        canvas = Image.fromarray(array)
    return np.asarray(canvas)


def episode(name: str, ticks: int, seed: int = 3):
    """Random valid commands from the default start, until ``ticks`` or the episode's end."""
    rng = random.Random(seed)
    worlds = [initial_world(load_scenario(name))]
    while len(worlds) <= ticks and not worlds[-1].over:
        worlds.append(step(worlds[-1], rng.choice(list(valid_commands(worlds[-1])))))
    return worlds


def differing(a: np.ndarray, b: np.ndarray, tolerance: int = 40) -> float:
    return float((np.abs(a.astype(int) - b.astype(int)).max(axis=2) > tolerance).mean())


def agent_slot(agent) -> str:
    return f"agent{agent.index}" + ("-stop" if agent.next_move == "stop" else "")


def colour_count(image: np.ndarray, colour) -> int:
    return int((image == np.array(colour, dtype=np.uint8)).all(axis=2).sum())


@pytest.mark.parametrize("cell", [17, 34])
def test_layers_laid_over_each_other_show_the_rendered_world(cell):
    worlds = episode("complex", 40)
    world = worlds[-1]
    plan = plan_overlay(world, ["up", "right", "right"], {"up": 1.0, "right": 0.5, "stop": 2.0})
    kwargs = dict(cell=cell, title="LEARCH N=5", note="paused", path=worlds[:-1], plan=plan)
    drawn = render.render_world(world, **kwargs)
    layered = compose(mk.world_marks(world, **kwargs))
    assert layered.shape == drawn.shape
    # the edges of turned triangles, of discs and the ends of lines differ by a pixel or so
    assert differing(layered, drawn) < 0.004
    layout = render.layout_for(world.scenario.width, world.scenario.height, cell)

    def cell_differs(position) -> float:
        x0, y0, x1, y1 = layout.cell_box(position)
        return differing(layered[y0:y1, x0:x1], drawn[y0:y1, x0:x1])

    assert cell_differs(world.robot) < 0.05
    assert all(cell_differs(agent.position) < 0.2 for agent in world.agents)
    header = slice(0, layout.header)
    assert np.array_equal(layered[header], drawn[header])
    for colour in (render.WINDOW, PLAN_ROBOT, render.ROBOT, render.AGENT, render.OBSTACLE):
        assert colour_count(layered, colour) == pytest.approx(colour_count(drawn, colour),
                                                              rel=0.2)


def test_every_mark_of_render_world_has_its_layer():
    worlds = episode("complex", 60)
    collided = [w for w in worlds if w.collided]
    assert collided  # the episode collides, so the crosses are checked below
    world = worlds[-1]
    plan = plan_overlay(world, ["up", "up"], {"up": 1.0, "down": 3.0})
    marks = mk.world_marks(world, cell=30, path=worlds[:-1], plan=plan)
    names = {name for name, _ in marks.sprites + marks.lines + marks.dots}
    assert {"map", "header", "robot", "window", "path", "dots", "plan-agents", "plan-path",
            "step1", "step2", "costs"} <= names
    assert {agent_slot(a) for a in world.agents} <= names
    assert sum(name.startswith("number") for name in names) >= len(world.scenario.waypoints) - 1
    for w in collided:
        assert f"cross{w.robot[0]}_{w.robot[1]}" in names
    layered = compose(marks)
    assert colour_count(layered, PLAN_ROBOT) > 30
    assert colour_count(layered, CROSS) > 0


def test_a_tick_keeps_the_map_and_moves_the_robot():
    scenario = load_scenario("complex")
    worlds = rollout(initial_world(scenario), ["up", "up"])
    before = mk.world_marks(worlds[1], cell=30, path=worlds[:1])
    after = mk.world_marks(worlds[2], cell=30, path=worlds[:2])
    assert mk.layer_of("map", before) == mk.layer_of("map", after)
    assert mk.layer_of("robot", before).key == mk.layer_of("robot", after).key
    assert mk.layer_of("robot", before).box != mk.layer_of("robot", after).box
    assert mk.layer_of("header", before) != mk.layer_of("header", after)
    # the same world gives the same layers (what a view compares to send nothing)
    assert mk.world_marks(worlds[2], cell=30, path=worlds[:2]) == after


def test_the_map_changes_when_a_waypoint_is_reached():
    worlds = episode("smooth-turn", 400, seed=1)
    world = worlds[0]
    reached = next(w for w in worlds if w.waypoint_index > world.waypoint_index)
    assert mk.layer_of("map", mk.world_marks(world)) != mk.layer_of("map", mk.world_marks(reached))


def test_agents_turn_one_picture_toward_their_next_move():
    world = initial_world(load_scenario("complex"))
    marks = mk.world_marks(world, cell=30)
    for agent in world.agents:
        sprite = mk.layer_of(agent_slot(agent), marks)
        assert sprite.key == ("agent", agent.next_move != "stop", 30)
        assert sprite.turns == mk.TURNS.get(agent.next_move, 0)
    assert mk.quarter_turn(0) == (0.0, 1.0, 0.0, 0.0)


def test_pictures_drawn_are_kept_within_a_byte_budget(monkeypatch):
    monkeypatch.setattr(mk, "CACHE_BYTES", 10_000)
    painted = []

    def paint(k):
        painted.append(k)
        return np.zeros((30, 30, 4), dtype=np.uint8)  # 3600 bytes

    for k in range(10):
        mk._cached(("budget-test", k), lambda k=k: paint(k))
    assert mk._cache_bytes <= 10_000
    mk._cached(("budget-test", 9), lambda: paint("again"))  # the newest is still there
    assert "again" not in painted
    mk._cached(("budget-test", 0), lambda: paint("again"))  # the oldest went first
    assert "again" in painted
