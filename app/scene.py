"""The worlds in the browser tab's 3-D scene, seen from above (docs/design.md §6).

Each browser tab has its own episodes, so each has its own scene nodes (``client.scene``),
one group per world, side by side in the plane ``z = 0``. A world is shown as the layers of
:mod:`learch.render.marks`: the map (grid, obstacles, waypoints) as one picture sent again
only when it changes (another scenario, size or waypoint reached), and what moves from tick
to tick as light nodes that are moved or repainted only when they change: small pictures
(the header, robot, agents, waypoint numbers, collision crosses, the plan's steps, the goal
arrow, the cost bars) and point clouds (the trail's dots; its lines, the perception window and
the plan's path and agent outlines as rows of square dots: viser's own lines are tone mapped,
its points keep their colours exactly). A tick thus sends a few positions and the header instead of a
picture of the whole canvas, and the browser decodes and uploads no big texture (what made
a click slow: ``benchmarks/browser_latency.py``).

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

from learch_app.frames import GAP as GRID_GAP, MARGIN, TOAST_ROOM, grid_size, grid_tracks
from learch.render.marks import Dots, Lines, Marks, Sprite, depth, quarter_turn

logger = logging.getLogger(__name__)

PIXELS_PER_UNIT = 100.0
FOV = math.radians(8.0)
"""A narrow vertical field of view: from this far away the scene looks nearly flat."""
DEFAULT_CANVAS = (880, 800)
"""Canvas size assumed until the browser reports its own (a 1280x800 window)."""
ROOT = "/learch-worlds"
LAYER_GAP = 0.002
"""Scene units between two layers of a world (drawing order, :data:`marks.LAYERS`)."""


def point_size(diameter: float) -> float:
    """viser's ``point_size`` of dots ``diameter`` canvas pixels wide in the fitted view (its
    shader draws a point twice as wide as ``point_size`` scene units: measured in Chromium
    with viser 1.1.1)."""
    return diameter / (2 * PIXELS_PER_UNIT)


class WorldNodes:
    """The nodes of one world's layers, kept by name and updated only where they changed."""

    def __init__(self, scene: viser.SceneApi, root: str, origin: tuple[float, float]):
        self.scene = scene
        self.root = root
        self.origin = origin
        """Top-left corner of the picture, in pixels with ``+y`` up."""
        self._nodes: dict[str, list] = {}
        """name -> [handle, what it shows (a Sprite, Lines or Dots), visible]."""

    def show(self, marks: Marks) -> None:
        named = [*marks.sprites, *[(n, x) for n, x in marks.lines if x.segments],
                 *[(n, x) for n, x in marks.dots if x.centres]]
        wanted = {name for name, _ in named}
        for name, layer in named:
            self._show(name, layer)
        for name, entry in self._nodes.items():
            if name not in wanted and entry[2]:
                entry[0].visible = entry[2] = False

    def remove(self) -> None:
        for handle, _, _ in self._nodes.values():
            handle.remove()
        self._nodes = {}

    def _show(self, name: str, layer) -> None:
        entry = self._nodes.get(name)
        if entry is not None and type(entry[1]) is not type(layer):
            entry[0].remove()
            entry = None
        if entry is None:
            self._nodes[name] = [self._add(name, layer), layer, True]
            return
        handle, shown, visible = entry
        if layer == shown and visible:
            return
        if isinstance(layer, Sprite):
            self._update_sprite(handle, shown, layer)
        else:
            self._update_points(handle, shown, layer)
        if not visible:
            handle.visible = True
        self._nodes[name] = [handle, layer, True]

    # ------------------------------------------------------------------ geometry

    def _point(self, x: float, y: float, layer: str) -> tuple[float, float, float]:
        ox, oy = self.origin
        return ((ox + x) / PIXELS_PER_UNIT, (oy - y) / PIXELS_PER_UNIT, depth(layer) * LAYER_GAP)

    def _centre(self, sprite: Sprite) -> tuple[float, float, float]:
        x0, y0, x1, y1 = sprite.box
        return self._point((x0 + x1) / 2, (y0 + y1) / 2, sprite.layer)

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

    def _add(self, name: str, layer):
        path = f"{self.root}/{name}"
        if isinstance(layer, Sprite):
            x0, y0, x1, y1 = layer.box
            return self.scene.add_image(
                path, layer.pixels(), render_width=(x1 - x0) / PIXELS_PER_UNIT,
                render_height=(y1 - y0) / PIXELS_PER_UNIT, format="png",
                wxyz=quarter_turn(layer.turns), position=self._centre(layer),
                cast_shadow=False, receive_shadow=False)
        if isinstance(layer, Lines):
            points, colours = self._segments(layer)
            size, shape = layer.width, "square"
        else:
            points, colours = self._dots(layer)
            size, shape = layer.diameter, "circle"
        return self.scene.add_point_cloud(
            path, points, colours, point_size=point_size(size), point_shape=shape,
            point_shading="flat", precision="float32")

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
