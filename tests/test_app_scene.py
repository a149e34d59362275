"""The scene's nodes of one world (learch_app.scene.WorldNodes), without a browser: a tick sends only
the layers that changed, the map stays, lines become rows of square dots."""

from __future__ import annotations

import numpy as np
import pytest

from learch_app.scene import PIXELS_PER_UNIT, WorldNodes, point_size
from learch.core.scenario import load_scenario
from learch.core.world import initial_world, rollout
from learch.render import marks as mk


class FakeHandle:
    """Records every property a scene node is given."""

    def __init__(self, log: list, name: str, **props):
        object.__setattr__(self, "_log", log)
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "props", dict(props, visible=True))
        object.__setattr__(self, "removed", False)

    def __setattr__(self, key, value):
        self._log.append((self.name, key))
        self.props[key] = value

    def __getattr__(self, key):
        return self.props[key]

    def remove(self):
        self._log.append((self.name, "remove"))
        object.__setattr__(self, "removed", True)


class FakeScene:
    def __init__(self):
        self.log: list = []
        self.handles: dict[str, FakeHandle] = {}

    def _add(self, kind, name, **props):
        self.log.append((name, f"add {kind}"))
        handle = self.handles[name] = FakeHandle(self.log, name, **props)
        return handle

    def add_image(self, name, image, render_width, render_height, **props):
        return self._add("image", name, image=image, render_width=render_width,
                         render_height=render_height, **props)

    def add_point_cloud(self, name, points, colors, **props):
        return self._add("points", name, points=points, colors=colors, **props)


@pytest.fixture
def worlds():
    return rollout(initial_world(load_scenario("complex")), ["up", "up", "right"])


def marks_at(worlds, k):
    return mk.world_marks(worlds[k], cell=30, path=worlds[:k], title="Demonstrate")


def test_the_first_picture_adds_every_layer_in_place(worlds):
    scene = FakeScene()
    marks = marks_at(worlds, 2)
    WorldNodes(scene, "/w", origin=(-400.0, 300.0)).show(marks)
    names = {name for name, _ in marks.sprites + marks.lines + marks.dots}
    assert {"map", "header", "robot", "path", "dots", "window"} <= names
    assert set(scene.handles) == {f"/w/{name}" for name in names}
    robot = mk.layer_of("robot", marks)
    x0, y0, x1, y1 = robot.box
    handle = scene.handles["/w/robot"]
    assert handle.position == pytest.approx(((-400 + (x0 + x1) / 2) / PIXELS_PER_UNIT,
                                             (300 - (y0 + y1) / 2) / PIXELS_PER_UNIT,
                                             mk.depth("robot") * 0.002))
    assert handle.render_width == pytest.approx(30 / PIXELS_PER_UNIT)
    assert np.array_equal(scene.handles["/w/map"].image, mk.layer_of("map", marks).pixels())
    # layers above layers, in the order render_world draws them
    z = {name: scene.handles[f"/w/{name}"].position[2]
         for name in ("map", "agent0", "robot", "number0") if f"/w/{name}" in scene.handles}
    assert z["map"] < z["agent0"] < z["robot"] < z["number0"]


def test_a_tick_moves_the_robot_and_repaints_little(worlds):
    scene = FakeScene()
    nodes = WorldNodes(scene, "/w", origin=(0.0, 0.0))
    nodes.show(marks_at(worlds, 1))
    scene.log.clear()
    nodes.show(marks_at(worlds, 2))
    changed = {(name.split("/")[-1], key) for name, key in scene.log}
    assert ("robot", "position") in changed and ("header", "image") in changed
    assert not any(name == "map" for name, _ in changed)
    repainted = [name for name, key in changed if key == "image"]
    assert len(repainted) <= 4  # the header, and maybe the goal arrow or an agent that stops
    scene.log.clear()
    nodes.show(marks_at(worlds, 2))  # the same picture again: nothing is sent
    assert scene.log == []


def test_layers_gone_are_hidden_and_come_back(worlds):
    scene = FakeScene()
    nodes = WorldNodes(scene, "/w", origin=(0.0, 0.0))
    nodes.show(marks_at(worlds, 2))
    assert "/w/path" in scene.handles
    nodes.show(marks_at(worlds, 0))  # no trail at tick 0
    assert scene.handles["/w/path"].visible is False
    nodes.show(marks_at(worlds, 2))
    assert scene.handles["/w/path"].visible is True


def test_lines_are_rows_of_square_dots_from_end_to_end():
    scene = FakeScene()
    nodes = WorldNodes(scene, "/w", origin=(0.0, 0.0))
    line = mk.Lines(((0.0, 5.0, 10.0, 5.0),), ((1, 2, 3),), 2.0, "window")
    nodes.show(mk.Marks((10, 10), (), (("line", line),), ()))
    handle = scene.handles["/w/line"]
    xs = handle.points[:, 0] * PIXELS_PER_UNIT
    assert xs.min() == pytest.approx(1.0) and xs.max() == pytest.approx(9.0)
    assert np.all(np.diff(np.sort(xs)) <= 2.0 + 1e-6)  # no gaps between the squares
    assert np.all(handle.colors == [1, 2, 3])
    assert handle.point_shape == "square" and handle.point_size == point_size(2.0)
