"""The worlds in the browser tab's 3-D scene, seen from above (docs/design.md §6).

Each browser tab has its own episodes, so each has its own scene nodes (``client.scene``),
one group per world, side by side in the plane ``z = 0``. A world is shown as the layers of
:mod:`learch.render.marks`, in three kinds of node:

* pictures, for what stays while a world plays: the map without its waypoints
  (:func:`learch_app.frames.static_map`), sent again only when the scenario or size changes,
  and the header's plain band (:func:`learch_app.pixels.band_of`);
* one *pixel cloud* per layer of the other small pictures (the header's text, waypoints,
  robot, agents, waypoint numbers, collision crosses, revisit counts, the plan's steps, the
  goal arrow, the cost bars, the help ring): a point cloud with one square point per pixel
  drawn (:func:`learch_app.pixels.pixel_cloud`), its points refilled when the layer changes;
* a point cloud per line or dots layer: the trail's dots; its lines, the perception window
  and the plan's path and agent outlines as rows of square dots (viser's points keep their
  colours exactly; its lines are tone mapped).

Why: one tick's changes reach the browser in one ``client.atomic()`` message, but the browser
(viser 1.1.1's client) applies them along three paths: a node's pose and visibility at the
next animation frame, its properties (points, colours) when React next renders, a frame or
so later, and a new or repainted picture when the browser has decoded it
(``useAsyncTexture``), later still (a new picture node is a white rectangle until then). A
tick that changes only points and colours, and adds only point clouds, changes the canvas in
one frame (``benchmarks/scene_pieces.py``, ``tests/test_app_browser_atomic.py``); a tick
that moved, hid or repainted nodes changed it in two or three. So no node is moved, turned
or hidden per tick: a sprite that moves or turns is drawn again where it now is, in its
layer's cloud, and a layer that empties keeps its node with one point out of sight
(:data:`NOTHING`). A tick sends some ten thousand points (the header's text, the agents)
and the browser decodes and uploads no texture (a picture of the whole canvas made a click
slow: ``benchmarks/browser_latency.py``).

Pictures are sent as PNG so cells stay crisp. viser has no orthographic camera: the camera
looks down from far along ``+z`` with a narrow field of view, ``+y`` up, at the distance
where one picture pixel is one canvas pixel. The layers are drawn at the cell size that fills
the canvas (:func:`learch_app.frames.fit_cell`); the camera is fitted again when the canvas or the
pictures change size, and on :meth:`WorldScene.fit` (the page's *Fit view* button), but not
on every redraw, so a person who zooms or pans keeps the view.
"""

from __future__ import annotations

import logging
import math
import threading
from typing import Sequence

import numpy as np
import viser

from learch_app.frames import (GAP as GRID_GAP, MARGIN, TOAST_ROOM, Still, grid_size,
                               grid_tracks)
from learch_app.pixels import band_of, pixel_cloud, solid_square, turned
from learch.render.marks import Dots, Lines, Marks, Sprite, depth, quarter_turn

logger = logging.getLogger(__name__)

PIXELS_PER_UNIT = 100.0
FOV = math.radians(8.0)
"""A narrow vertical field of view: from this far away the scene looks nearly flat."""
DEFAULT_CANVAS = (880, 800)
"""Canvas size assumed until the browser reports its own (a 1280x800 window)."""
ROOT = "/learch-worlds"
LAYER_GAP = 0.002
"""Scene units between two layers of a world (drawing order, :data:`marks.LAYERS`); a layer's
clouds lie half a gap above its pictures (the waypoints over the map)."""
CLOUD_PIXEL = 1.0
"""The canvas pixels a pixel cloud's square point covers in the fitted view."""


IDENTITY = (-1.0, 0.0, 0.0, 0.0)
"""The orientation of every cloud node: no turn, written as the negated quaternion (the same
rotation). viser 1.1.1 sends no orientation for a new node whose ``wxyz`` is its default
``(1, 0, 0, 0)``, and the browser keeps the pose of a removed node of the same name (an
agent was drawn turned as it was last in Demonstrate, after Compare rebuilt the worlds)."""


NOTHING = (np.array([[0.0, 0.0, 1e6]], dtype=np.float32), np.zeros((1, 3), dtype=np.uint8))
"""What an empty cloud shows: one point far above the camera (never drawn)."""


def _cloud_name(layer: str, side: int) -> str:
    return f"pixels-{layer}" if side == 1 else f"squares{side}-{layer}"


def _kind(layer) -> str:
    if isinstance(layer, Sprite):
        # the library's map (its waypoints drawn in) is too big for a cloud
        still = isinstance(layer, Still) or layer.key[:1] == ("map",)
        return "picture" if still else "cloud"
    return "lines" if isinstance(layer, Lines) else "dots"


def point_size(diameter: float) -> float:
    """viser's ``point_size`` of dots ``diameter`` canvas pixels wide in the fitted view (its
    shader draws a point twice as wide as ``point_size`` scene units: measured in Chromium
    with viser 1.1.1)."""
    return diameter / (2 * PIXELS_PER_UNIT)


class WorldNodes:
    """The nodes of one world's layers, updated only where they changed: a picture node per
    still sprite, a cloud node per layer of the other sprites (all its sprites' pixels), a
    point-cloud node per line or dots layer. Only pictures are ever hidden (they do not
    change per tick); an empty cloud keeps its node with one point out of sight
    (:data:`NOTHING`): the browser applies visibility in the frame before the points, which
    split a tick in two frames."""

    def __init__(self, scene: viser.SceneApi, root: str, origin: tuple[float, float]):
        self.scene = scene
        self.root = root
        self.origin = origin
        """Top-left corner of the picture, in pixels with ``+y`` up."""
        self._pictures: dict[str, list] = {}
        """name -> [handle, the still Sprite shown, visible]."""
        self._clouds: dict[tuple[str, int], list] = {}
        """(layer, side) -> [handle, the sprites shown (a tuple, maybe empty)]: side 1 for
        the layer's pixel cloud, more for its solid squares that wide (:func:`solid_square`)."""
        self._points: dict[str, list] = {}
        """name -> [handle, the Lines or Dots shown (``None`` when empty), the last shown]."""

    def show(self, marks: Marks) -> None:
        pictures: dict[str, Sprite] = {}
        layers: dict[tuple[str, int], list[Sprite]] = {}
        for name, sprite in marks.sprites:
            if _kind(sprite) == "picture":
                pictures[name] = sprite
                continue
            band = band_of(sprite)
            if band is not None:
                pictures[f"{name}-band"] = band[0]
            square = solid_square(sprite)
            layers.setdefault((sprite.layer, square[0] if square else 1), []).append(sprite)
        for name, sprite in pictures.items():
            self._show_picture(name, sprite)
        for name, entry in self._pictures.items():
            if name not in pictures and entry[2]:
                entry[0].visible = entry[2] = False
        for cloud in sorted(set(layers) | set(self._clouds),
                            key=lambda c: (depth(c[0]), c[1])):
            self._show_cloud(cloud, tuple(layers.get(cloud, ())))
        drawn = {name: x for name, x in (*marks.lines, *marks.dots)
                 if (x.segments if isinstance(x, Lines) else x.centres)}
        for name in [*drawn, *(n for n in self._points if n not in drawn)]:
            self._show_points(name, drawn.get(name))

    def remove(self) -> None:
        for group in (self._pictures, self._clouds, self._points):
            for entry in group.values():
                entry[0].remove()
            group.clear()

    def handle(self, name: str):
        """The node showing ``name``: a picture's or a line layer's name, ``pixels-<layer>``
        for a layer's pixel cloud or ``squares<side>-<layer>`` for its squares (for tests)."""
        for (layer, side), entry in self._clouds.items():
            if name == _cloud_name(layer, side):
                return entry[0]
        return (self._pictures.get(name) or self._points[name])[0]

    def _show_picture(self, name: str, sprite: Sprite) -> None:
        entry = self._pictures.get(name)
        if entry is None:
            self._pictures[name] = [self._add_picture(name, sprite), sprite, True]
            return
        handle, shown, visible = entry
        if sprite != shown:
            self._update_sprite(handle, shown, sprite)
        if not visible:
            handle.visible = True
        self._pictures[name] = [handle, sprite, True]

    def _show_cloud(self, cloud: tuple[str, int], sprites: tuple[Sprite, ...]) -> None:
        layer, side = cloud
        entry = self._clouds.get(cloud)
        if entry is not None and entry[1] == sprites:
            return
        if entry is None and not sprites:
            return
        if not sprites:
            points, colours = NOTHING
        elif side == 1:
            clouds = [pixel_cloud(s) for s in sprites]
            points = np.concatenate([self._cloud_at(s, c[0]) for s, c in zip(sprites, clouds)])
            colours = np.concatenate([c[1] for c in clouds])
        else:
            centres = np.array([[*solid_square(s)[1], 0.0] for s in sprites], dtype=np.float32)
            points = np.concatenate([self._cloud_at(s, c[None]) for s, c in zip(sprites, centres)])
            colours = np.array([pixel_cloud(s)[1][0] for s in sprites], dtype=np.uint8)
        if not len(points):
            points, colours = NOTHING
        if entry is None:
            self._clouds[cloud] = [self.scene.add_point_cloud(
                f"{self.root}/{_cloud_name(layer, side)}", points, colours,
                point_size=point_size(CLOUD_PIXEL * side), point_shape="square",
                point_shading="flat", precision="float32", wxyz=IDENTITY,
                position=(0.0, 0.0, depth(layer) * LAYER_GAP + LAYER_GAP / 2)), sprites]
            return
        handle, shown = entry
        handle.points = points
        if [s.key for s in sprites] != [s.key for s in shown]:
            handle.colors = colours
        entry[1] = sprites

    def _show_points(self, name: str, layer) -> None:
        entry = self._points.get(name)
        if entry is not None and layer is not None and type(entry[2]) is not type(layer):
            entry[0].remove()
            del self._points[name]
            entry = None
        if entry is None:
            if layer is not None:
                self._points[name] = [self._add_points(name, layer), layer, layer]
            return
        handle, shown, last = entry
        if layer == shown:
            return
        if layer is None:
            handle.points, handle.colors = NOTHING
        else:
            self._update_points(handle, last, layer)
            entry[2] = layer
        entry[1] = layer

    # ------------------------------------------------------------------ geometry

    def _point(self, x: float, y: float, layer: str) -> tuple[float, float, float]:
        ox, oy = self.origin
        return ((ox + x) / PIXELS_PER_UNIT, (oy - y) / PIXELS_PER_UNIT, depth(layer) * LAYER_GAP)

    def _centre(self, sprite: Sprite) -> tuple[float, float, float]:
        x0, y0, x1, y1 = sprite.box
        return self._point((x0 + x1) / 2, (y0 + y1) / 2, sprite.layer)

    def _cloud_at(self, sprite: Sprite, points: np.ndarray) -> np.ndarray:
        """A sprite's pixel cloud (:func:`pixel_cloud`) where the sprite is, turned, in its
        layer's cloud node (at ``z`` 0 in it: the node lies at the layer's height)."""
        points = turned(points, sprite.turns) / PIXELS_PER_UNIT
        x, y, _ = self._centre(sprite)
        points[:, 0] += x
        points[:, 1] += y
        return points

    def _segments(self, lines: Lines) -> tuple[np.ndarray, np.ndarray]:
        """Lines as square dots ``width`` wide, one every ``width`` pixels or closer, from end
        to end (their colours are exact; viser's lines are tone mapped)."""
        points, colours = [], []
        half = lines.width / 2
        for (x0, y0, x1, y1), colour in zip(lines.segments, lines.colours):
            length = math.hypot(x1 - x0, y1 - y0)
            inner = max(length - lines.width, 0.0)
            count = max(1, math.ceil(inner / lines.width)) + 1
            ux, uy = ((x1 - x0) / length, (y1 - y0) / length) if length else (0.0, 0.0)
            for k in range(count):
                at = (half + inner * k / (count - 1)) if length > lines.width else length / 2
                points.append(self._point(x0 + ux * at, y0 + uy * at, lines.layer))
                colours.append(colour)
        return np.array(points, dtype=np.float32), np.array(colours, dtype=np.uint8)

    def _dots(self, dots: Dots) -> tuple[np.ndarray, np.ndarray]:
        points = np.array([self._point(x, y, dots.layer) for x, y in dots.centres],
                          dtype=np.float32)
        return points, np.array(dots.colours, dtype=np.uint8)

    # ------------------------------------------------------------------ nodes

    def _add_picture(self, name: str, sprite: Sprite):
        x0, y0, x1, y1 = sprite.box
        return self.scene.add_image(
            f"{self.root}/{name}", sprite.pixels(), render_width=(x1 - x0) / PIXELS_PER_UNIT,
            render_height=(y1 - y0) / PIXELS_PER_UNIT, format="png",
            wxyz=quarter_turn(sprite.turns), position=self._centre(sprite),
            cast_shadow=False, receive_shadow=False)

    def _add_points(self, name: str, layer):
        if isinstance(layer, Lines):
            points, colours = self._segments(layer)
            size, shape = layer.width, "square"
        else:
            points, colours = self._dots(layer)
            size, shape = layer.diameter, "circle"
        return self.scene.add_point_cloud(
            f"{self.root}/{name}", points, colours, point_size=point_size(size),
            point_shape=shape, point_shading="flat", precision="float32")

    def _update_sprite(self, handle, shown: Sprite, sprite: Sprite) -> None:
        """Move, turn, resize or repaint a picture node."""
        width, height = sprite.box[2] - sprite.box[0], sprite.box[3] - sprite.box[1]
        if (width, height) != (shown.box[2] - shown.box[0], shown.box[3] - shown.box[1]):
            handle.render_width = width / PIXELS_PER_UNIT
            handle.render_height = height / PIXELS_PER_UNIT
        if sprite.key != shown.key:
            handle.image = sprite.pixels()
        if sprite.box != shown.box or sprite.layer != shown.layer:
            handle.position = self._centre(sprite)
        if sprite.turns != shown.turns:
            handle.wxyz = quarter_turn(sprite.turns)

    def _update_points(self, handle, shown, layer) -> None:
        """Update lines or dots in place (there is at least one)."""
        if isinstance(layer, Lines):
            points, colours = self._segments(layer)
            size, shown_size = layer.width, shown.width
        else:
            points, colours = self._dots(layer)
            size, shown_size = layer.diameter, shown.diameter
        if size != shown_size:
            handle.point_size = point_size(size)
        handle.points = points
        handle.colors = colours


class WorldScene:
    """The worlds shown in one client's scene."""

    def __init__(self, client: viser.ClientHandle):
        self.client = client
        self._lock = threading.RLock()
        self._worlds: list[WorldNodes] = []
        self._sizes: tuple[tuple[int, int], ...] = ()
        self._columns = 1
        self._fitted: tuple | None = None
        self._canvas: tuple[int, int] | None = None
        self._marks: tuple[Marks, ...] = ()
        self.on_resize = None
        """Called (no arguments) when the browser reports a new canvas size."""
        self.shown = 0
        """Pictures sent so far (benchmarks wait on it)."""
        client.camera.on_update(self._camera_moved)

    @property
    def lock(self) -> threading.RLock:
        """The scene's one lock: held while a picture is shown or the view fitted, and by the
        page for a whole redraw (picture, layout, show), so two redraws never interleave."""
        return self._lock

    # ------------------------------------------------------------------ canvas

    def canvas(self) -> tuple[int, int]:
        """The canvas size in pixels, as the browser last reported it."""
        return self._canvas or DEFAULT_CANVAS

    def _camera_moved(self, camera) -> None:
        try:
            size = (int(camera.image_width), int(camera.image_height))
        except (AssertionError, AttributeError):  # not reported yet
            return
        if size[0] <= 0 or size[1] <= 0 or size == self._canvas:
            return
        self._canvas = size
        if self.on_resize is not None:
            self.on_resize()

    # ------------------------------------------------------------------ pictures

    def show(self, pictures: Sequence[Marks], columns: int = 0) -> None:
        """Show these worlds in a grid, ``columns`` to a row (all in one row if 0; rows
        top-aligned, the grid centred on the canvas), replacing the ones shown; only the
        layers that changed are sent, in one message (``client.atomic()``)."""
        columns = columns or len(pictures) or 1
        with self._lock, self.client.atomic():
            new_sizes = tuple(m.size for m in pictures)
            if (new_sizes, columns) != (self._sizes, self._columns):
                self._rebuild(new_sizes, columns)
            for nodes, marks in zip(self._worlds, pictures):
                nodes.show(marks)
            self._marks = tuple(pictures)
            if self._fitted != (self._sizes, self._columns, self.canvas()):
                self._fit()
            self.shown += 1

    def _rebuild(self, new_sizes, columns: int) -> None:
        for nodes in self._worlds:
            nodes.remove()
        self._worlds = []
        for i, (origin, _) in enumerate(zip(self.origins(new_sizes, columns), new_sizes)):
            self._worlds.append(WorldNodes(self.client.scene, f"{ROOT}/{i}", origin))
        self._sizes, self._columns = new_sizes, columns

    def origins(self, new_sizes, columns: int) -> list[tuple[float, float]]:
        """Pixel top-left corners (``+y`` up, the canvas centre at 0) of pictures laid out in
        a grid, centred across the canvas and :data:`~learch_app.frames.TOAST_ROOM` below
        its top when there is room, each centred in its column."""
        if not new_sizes:
            return []
        total_w, total_h = grid_size(new_sizes, columns)
        widths, heights = grid_tracks(new_sizes, columns)
        canvas_w, canvas_h = self.canvas()
        # half a pixel off when the parities differ, so image pixels land on canvas pixels
        dx = ((canvas_w - total_w) % 2) / 2
        left = -total_w / 2 + dx
        # below the notifications' corner when there is room (centred if there is more)
        free = canvas_h - total_h
        top = canvas_h / 2 - int(min(max(free / 2, TOAST_ROOM), max(free - MARGIN, 0)))
        origins = []
        for i, (w, _) in enumerate(new_sizes):
            row, column = divmod(i, len(widths))
            x = left + sum(widths[:column]) + GRID_GAP * column + (widths[column] - w) // 2
            y = top - sum(heights[:row]) - GRID_GAP * row
            origins.append((x, y))
        return origins

    def fit(self) -> None:
        """Look straight down at the pictures, one image pixel per canvas pixel."""
        with self._lock:
            self._fit()

    def _fit(self) -> None:
        camera = self.client.camera
        if camera.update_timestamp == 0.0:  # the browser has not reported its camera yet
            self._fitted = None
            return
        canvas_w, canvas_h = self.canvas()
        zoom = 1.0
        if self._sizes:  # worlds larger than the canvas (at the smallest cells): step back
            total_w, total_h = grid_size(self._sizes, self._columns)
            zoom = max(1.0, total_w / canvas_w, total_h / canvas_h)
        distance = zoom * canvas_h / (2 * math.tan(FOV / 2) * PIXELS_PER_UNIT)
        with self.client.atomic():
            camera.fov = FOV
            camera.up_direction = (0.0, 1.0, 0.0)
            camera.position = (0.0, 0.0, distance)
            camera.look_at = (0.0, 0.0, 0.0)
        self._fitted = (self._sizes, self._columns, (canvas_w, canvas_h))

    @property
    def columns(self) -> int:
        """Worlds to a row in the grid shown (for tests)."""
        return self._columns

    @property
    def shown_sizes(self) -> tuple[tuple[int, int], ...]:
        """Pixel sizes of the pictures shown (for tests)."""
        return self._sizes

    @property
    def shown_marks(self) -> tuple[Marks, ...]:
        """The layers shown, one :class:`~learch.render.marks.Marks` per world (for tests)."""
        return self._marks
