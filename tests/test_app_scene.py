"""The scene's nodes of one world (learch_app.scene.WorldNodes), without a browser: a tick sends only
the layers that changed and only as points (no picture repainted, no node moved or hidden), the
map stays, small pictures become pixel clouds, lines become rows of square dots."""

from __future__ import annotations

import numpy as np
import pytest

from learch_app.frames import static_map
from learch_app.headers import fit_header
from learch_app.scene import PIXELS_PER_UNIT, WorldNodes, point_size, solid_square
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


def app_marks(worlds, k):
    """What the app shows: the header wrapped, the map without its waypoints."""
    world = worlds[k]
    marks = fit_header(marks_at(worlds, k), world, cell=30, title="Demonstrate", note="")
    return static_map(marks, world, cell=30)


def cloud_pixels(handle, origin=(0.0, 0.0)) -> set[tuple[int, int]]:
    """The picture pixels ``(column, row)`` a pixel cloud's points stand for."""
    ox, oy = origin
    xs = handle.points[:, 0] * PIXELS_PER_UNIT - ox - 0.5
    ys = oy - handle.points[:, 1] * PIXELS_PER_UNIT - 0.5
    return set(zip(np.rint(xs).astype(int).tolist(), np.rint(ys).astype(int).tolist()))


def test_the_first_picture_adds_pictures_and_one_cloud_per_layer(worlds):
    scene = FakeScene()
    marks = marks_at(worlds, 2)
    WorldNodes(scene, "/w", origin=(-400.0, 300.0)).show(marks)
    layers = {s.layer for _, s in marks.sprites if s.layer != "map"}
    lines = {name for name, _ in marks.lines + marks.dots}
    assert {"robot", "agents", "header", "arrow", "numbers"} <= layers
    assert {"path", "dots", "window"} <= lines
    # the library's map (waypoints drawn in) and the header's band are pictures; a solid
    # square (an agent that stays) is one point in its layer's cloud of squares that wide
    clouds = set()
    for _, sprite in marks.sprites:
        if sprite.layer != "map":
            square = solid_square(sprite)
            clouds.add(f"/w/squares{square[0]}-{sprite.layer}" if square else
                       f"/w/pixels-{sprite.layer}")
    assert set(scene.handles) == {"/w/map", "/w/header-band"} | clouds | \
        {f"/w/{name}" for name in lines}
    assert np.array_equal(scene.handles["/w/map"].image, mk.layer_of("map", marks).pixels())
    band = scene.handles["/w/header-band"].image
    assert np.all(band == band[0, 0])
    # the robot's cloud is its picture's drawn pixels, where the picture is
    robot = mk.layer_of("robot", marks)
    x0, y0, x1, y1 = robot.box
    alpha = robot.pixels()[..., 3]
    rows, cols = np.nonzero(alpha)
    assert cloud_pixels(scene.handles["/w/pixels-robot"], (-400.0, 300.0)) == \
        {(x0 + c, y0 + r) for r, c in zip(rows.tolist(), cols.tolist())}
    handle = scene.handles["/w/pixels-robot"]
    assert handle.point_shape == "square" and handle.point_size == point_size(1.0)
    # layers above layers, in the order render_world draws them
    z = {name: scene.handles[f"/w/{name}"].position[2]
         for name in ("map", "pixels-agents", "pixels-robot", "pixels-numbers")}
    assert z["map"] < z["pixels-agents"] < z["pixels-robot"] < z["pixels-numbers"]


def test_the_header_cloud_is_its_text_over_the_band(worlds):
    scene = FakeScene()
    marks = app_marks(worlds, 2)
    WorldNodes(scene, "/w", origin=(0.0, 0.0)).show(marks)
    header = mk.layer_of("header", marks).pixels()
    handle = scene.handles["/w/pixels-header"]
    text = np.any(header != header[0, 0], axis=2)
    assert len(handle.points) == int(text.sum()) > 100
    rows, cols = np.nonzero(text)
    assert cloud_pixels(handle) == set(zip(cols.tolist(), rows.tolist()))
    assert {tuple(c) for c in handle.colors.tolist()} == \
        {tuple(c) for c in header[text].tolist()}


def test_a_tick_sends_points_only(worlds):
    """No picture is added, repainted, moved or hidden, and no node is moved or hidden: the
    browser shows a new picture frames late and applies poses and visibility a frame before
    points (docs/design.md §6). New clouds (the trail's first step) are points too."""
    scene = FakeScene()
    nodes = WorldNodes(scene, "/w", origin=(0.0, 0.0))
    nodes.show(app_marks(worlds, 1))
    scene.log.clear()
    nodes.show(app_marks(worlds, 2))
    changed = {(name.split("/")[-1], key) for name, key in scene.log}
    assert ("pixels-robot", "points") in changed and ("pixels-header", "points") in changed
    assert {key for _, key in changed} <= {"points", "colors", "add points"}
    assert not any(name in ("map", "header-band") for name, _ in changed)
    scene.log.clear()
    nodes.show(app_marks(worlds, 2))  # the same picture again: nothing is sent
    assert scene.log == []


def test_reaching_a_waypoint_repaints_no_picture():
    import dataclasses

    world = initial_world(load_scenario("complex"))
    reached = dataclasses.replace(world, waypoint_index=1)  # the same tick, one waypoint on
    scene = FakeScene()
    nodes = WorldNodes(scene, "/w", origin=(0.0, 0.0))
    marks = [static_map(mk.world_marks(w, cell=30, min_width=0), w, cell=30)
             for w in (world, reached)]
    assert mk.layer_of("map", marks[0]) == mk.layer_of("map", marks[1])
    nodes.show(marks[0])
    scene.log.clear()
    nodes.show(marks[1])
    assert {key for _, key in scene.log} <= {"points", "colors"}
    squares = [name for name in scene.handles if name.startswith("/w/squares")
               and name.endswith("-map")]
    assert len(squares) == 1  # the waypoints: one square point each
    assert len(scene.handles[squares[0]].points) == len(world.scenario.waypoints)
    assert (squares[0], "colors") in scene.log


def test_a_layer_gone_keeps_its_node_with_nothing_in_sight(worlds):
    scene = FakeScene()
    nodes = WorldNodes(scene, "/w", origin=(0.0, 0.0))
    nodes.show(marks_at(worlds, 2))
    assert "/w/path" in scene.handles
    nodes.show(marks_at(worlds, 0))  # no trail at tick 0
    path = scene.handles["/w/path"]
    assert path.visible is True and len(path.points) == 1 and path.points[0, 2] > 1000
    nodes.show(marks_at(worlds, 2))
    assert len(scene.handles["/w/path"].points) > 1


def test_a_solid_square_is_one_point_as_wide():
    square = np.zeros((10, 10, 4), dtype=np.uint8)
    square[2:8, 3:9] = (10, 20, 30, 255)  # 6x6 pixels, columns 3..8, rows 2..7
    sprite = mk.Sprite(("probe-square",), (100, 200, 110, 210), "agents", paint=lambda: square)
    assert solid_square(sprite)[0] == 6
    scene = FakeScene()
    WorldNodes(scene, "/w", origin=(0.0, 0.0)).show(mk.Marks((200, 300), (("a", sprite),), (), ()))
    handle = scene.handles["/w/squares6-agents"]
    assert handle.point_size == point_size(6.0) and handle.points.shape == (1, 3)
    # its centre is the block's: x 103..109, y 202..208 in the picture
    assert handle.points[0, 0] * PIXELS_PER_UNIT == pytest.approx(106.0)
    assert -handle.points[0, 1] * PIXELS_PER_UNIT == pytest.approx(205.0)
    assert handle.colors.tolist() == [[10, 20, 30]]
    ragged = square.copy()
    ragged[2, 3, 3] = 128  # one half-transparent corner: pixels, not a square
    assert solid_square(mk.Sprite(("probe-ragged",), (0, 0, 10, 10), "agents",
                                  paint=lambda: ragged)) is None


def test_turned_sprites_keep_their_pixels_on_the_grid():
    square = np.zeros((4, 4, 4), dtype=np.uint8)
    square[0, 0] = (255, 0, 0, 255)  # top-left pixel
    sprite = mk.Sprite(("probe",), (0, 0, 4, 4), "agents", turns=1,
                       paint=lambda: square)
    scene = FakeScene()
    WorldNodes(scene, "/w", origin=(0.0, 0.0)).show(mk.Marks((4, 4), (("a", sprite),), (), ()))
    # a quarter turn counter-clockwise on screen takes the top-left pixel to the bottom-left
    assert cloud_pixels(scene.handles["/w/pixels-agents"]) == {(0, 3)}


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
