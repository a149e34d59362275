"""What the scene shows of each activity (docs/design.md §6): the episodes' frozen views as
:class:`~learch.render.movie.Track` pictures at the tick shown, with the cell size that fills
the browser's canvas, as layers (:func:`render_marks`, :mod:`learch.render.marks`) that the
scene updates piece by piece (an export draws the same tracks whole, with
:func:`learch.render.movie.track_image`). No viser here: :mod:`learch_app.scene` puts the layers in the
3-D scene.

A tick's scene update is only points (:mod:`learch_app.scene`, docs/design.md §6): the map's
picture is drawn without its waypoints (:func:`static_map`), so it changes only with the
scenario and size, and each waypoint's square is a small sprite of its own (drawn as points).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import TYPE_CHECKING, Sequence

import numpy as np

from learch_app import text
from learch_app.headers import fit_header, picture_size
from learch_app.episodes.correct import CorrectPhase
from learch_app.episodes.demonstrate import DemoPhase
from learch.render import image as img
from learch.render.marks import Marks, Sprite, with_help_mark, world_marks
from learch.render.movie import Track

if TYPE_CHECKING:  # pragma: no cover
    from learch_app.episodes.compare import CompareView
    from learch_app.episodes.correct import CorrectView
    from learch_app.episodes.demonstrate import DemonstrateView
    from learch.core.scenario import Scenario

GAP = 16
"""Pixels between two worlds shown side by side."""
MARGIN = 12
"""Pixels kept free around the pictures, inside the canvas."""
TOAST_ROOM = 96
"""Pixels kept free above the worlds when the canvas has room: viser shows notifications at
the canvas's top-left (one notice is about 80 pixels tall), and they covered the header."""
MIN_CELL, MAX_CELL = 8, 96


@dataclasses.dataclass(frozen=True)
class Still(Sprite):
    """A sprite the scene shows as a picture whatever its layer: what stays while a world
    plays (the map without its waypoints, the header's plain band)."""


@dataclasses.dataclass(frozen=True)
class Picture:
    """One activity's worlds at the tick shown, side by side."""

    tracks: tuple[Track, ...]
    index: int
    """The index of the world shown in each track (a track that ended stays on its last)."""
    asking: tuple[int, ...] = ()
    """The tracks whose robot asks for help at the tick shown (ringed: a help marker)."""

    @property
    def scenario(self) -> "Scenario":
        return self.tracks[0].worlds[0].scenario


def shown_plans(picture: Picture) -> list[tuple[str, object]]:
    """``(label, plan or None)`` of every track that has plans, at the tick shown."""
    shown = []
    for track in picture.tracks:
        if not track.plans:
            continue
        k = min(max(picture.index, 0), len(track.worlds) - 1)
        shown.append((track.label, track.plans[k] if k < len(track.plans) else None))
    return shown


def plans_panel(picture: Picture | None) -> str:
    """The panel's list of the plans shown and their first commands' costs (the scene draws
    the cost bars only: their labels were 7 pixels, docs/design.md §6)."""
    if picture is None:
        return ""
    return text.plans_table([text.plan_costs(label, plan) for label, plan in shown_plans(picture)])


def demonstrate_picture(view: "DemonstrateView") -> Picture:
    if view.watching is not None:
        w = view.watching
        return Picture((Track(f"Watching {w.source}", w.worlds, (), "saved"),), w.shown_index)
    note = "episode over" if view.phase is DemoPhase.ENDED else "recording"
    return Picture((Track("Demonstrate", view.worlds, (), note),), len(view.worlds) - 1)


def compare_tracks(view: "CompareView") -> tuple[Track, ...]:
    """Both sides, every tick played, with their plans (what an export writes)."""
    return tuple(Track(side.key.label, side.worlds, side.plans, text.side_note(side))
                 for side in view.sides)


def compare_picture(view: "CompareView") -> Picture:
    index = view.shown_index
    tracks = tuple(Track(side.key.label, side.worlds, side.plans,
                         text.side_note(side.at(index))) for side in view.sides)
    return Picture(tracks, index)


def correct_picture(view: "CorrectView") -> Picture:
    index = view.shown_index
    plans = tuple(view.plan if k == index else None for k in range(index + 1))
    note = view.phase.value
    if view.phase is CorrectPhase.DRIVING and view.cursor is not None:
        note = "stepped back"
    asking = view.asking is not None and index == len(view.worlds) - 1
    if asking:
        note = f"asks for help: {view.asking.reason}"
    return Picture((Track(f"Correct {view.key.label}", view.worlds, plans, note),), index,
                   asking=(0,) if asking else ())


def train_picture(scenario: "Scenario", models: Sequence[tuple[str, object]]) -> Picture:
    """What each trained model plans at the scenario's start (Train: N=1 next to N=5)."""
    from learch_app.episodes.common import plan_of
    from learch.core.world import initial_world

    world = initial_world(scenario)
    return Picture(tuple(Track(label, (world,), (plan_of(policy, world),), "plan at the start")
                         for label, policy in models), 0)


def picture_sizes(scenario: "Scenario", titles: Sequence[str], cell: int) -> list[tuple[int, int]]:
    """The pixel size of each world's picture at this cell size (by its title: the header
    wraps to the world's width, :mod:`learch_app.headers`)."""
    return [picture_size(scenario.width, scenario.height, scenario.name, cell, t)
            for t in titles]


def grid_size(sizes: Sequence[tuple[int, int]], columns: int) -> tuple[int, int]:
    """``(width, height)`` of pictures laid out row by row, ``columns`` to a row, :data:`GAP`
    apart (a column as wide as its widest picture, a row as tall as its tallest)."""
    widths, heights = grid_tracks(sizes, columns)
    return (sum(widths) + GAP * (len(widths) - 1), sum(heights) + GAP * (len(heights) - 1))


def grid_tracks(sizes: Sequence[tuple[int, int]], columns: int) -> tuple[list[int], list[int]]:
    """The width of each column and the height of each row of the grid."""
    columns = max(1, min(columns, len(sizes)))
    widths = [max(w for w, _ in sizes[c::columns]) for c in range(columns)]
    rows = -(-len(sizes) // columns)
    heights = [max(h for _, h in sizes[r * columns:(r + 1) * columns]) for r in range(rows)]
    return widths, heights


def fit_cell(scenario: "Scenario", titles: Sequence[str], width: int, height: int,
             columns: int) -> int:
    """The largest cell size at which the worlds (one per title) fit ``columns`` to a row in a
    ``width`` x ``height`` canvas, :data:`MARGIN` kept free around them and
    :data:`TOAST_ROOM` above (at least :data:`MIN_CELL`)."""
    return _fit_cell((scenario.width, scenario.height, scenario.name), tuple(titles), width,
                     height, columns)


@functools.lru_cache(maxsize=256)
def _fit_cell(shape: tuple[int, int, str], titles: tuple[str, ...], width: int, height: int,
              columns: int) -> int:
    """:func:`fit_cell`, cached: each redraw asks again, and each cell size tried measures
    the headers' words."""
    width, height = width - 2 * MARGIN, height - MARGIN - TOAST_ROOM
    for cell in range(MAX_CELL, MIN_CELL, -1):
        sizes = [picture_size(*shape, cell, t) for t in titles]
        w, h = grid_size(sizes, columns)
        if w <= width and h <= height:
            return cell
    return MIN_CELL


def arrange(picture: Picture, width: int, height: int) -> tuple[int, int]:
    """``(cell, columns)``: the grid (``columns`` worlds to a row) whose cells are biggest in a
    ``width`` x ``height`` canvas; of two as big, the one with more worlds side by side."""
    titles = tuple(track.label for track in picture.tracks)
    best = (0, 1)
    for columns in range(1, len(titles) + 1):
        cell = fit_cell(picture.scenario, titles, width, height, columns)
        if cell >= best[0]:
            best = (cell, columns)
    return best


def render_marks(picture: Picture, cell: int, show_plan: bool = True) -> list[Marks]:
    """The layers of the tracks at the tick shown, one :class:`Marks` per track (ringed where
    the robot asks for help), each as wide as its map, with a header that wraps to it."""
    marks = []
    for k, track in enumerate(picture.tracks):
        world = track.worlds[min(max(picture.index, 0), len(track.worlds) - 1)]
        shown = track_marks(track, picture.index, cell=cell, show_plan=show_plan)
        if k in picture.asking:
            shown = with_help_mark(shown, world, cell=cell, min_width=0)
        shown = fit_header(shown, world, cell=cell, title=track.label, note=track.note)
        marks.append(static_map(shown, world, cell=cell))
    return marks


def static_map(marks: Marks, world, *, cell: int) -> Marks:
    """``marks`` (of ``world``, no minimum width) with the map's picture drawn without the
    waypoints, as a :class:`Still` keyed by the scenario and layout only, and each waypoint's
    square (reached, active or to come) as a sprite ``waypoint<i>`` of the map layer: reaching
    a waypoint then changes three small sprites and no big picture."""
    scenario = world.scenario
    layout = img.layout_for(scenario.width, scenario.height, cell, min_width=0)
    named = dict(marks.sprites)
    old = named.get("map")
    if old is None:
        return marks
    x0, y0, x1, y1 = old.box
    dy = y0 - layout.header
    flat = dataclasses.replace(layout, header=0)

    def paint_map() -> np.ndarray:
        from PIL import Image, ImageDraw

        image = Image.new("RGB", (x1 - x0, y1 - y0), img.BACKGROUND)
        img.draw_grid(ImageDraw.Draw(image), world, flat)
        return np.asarray(image, dtype=np.uint8).copy()

    still = Still(("still-map", scenario.name, scenario.obstacles.tobytes(), layout), old.box,
                  "map", paint=paint_map)
    waypoints = []
    for i, position in enumerate(scenario.waypoints):
        fill = img.WAYPOINT_REACHED if i < world.waypoint_index else \
            img.WAYPOINT_ACTIVE if i == world.waypoint_index else img.WAYPOINT_FUTURE
        bx0, by0, bx1, by1 = layout.cell_box(position)
        box = (bx0, by0 + dy, bx1, by1 + dy)
        waypoints.append((f"waypoint{i}", Sprite(
            ("waypoint", fill, cell), box, "map",
            paint=lambda fill=fill: _square(cell, fill))))
    sprites = [(n, still if n == "map" else x) for n, x in marks.sprites]
    return dataclasses.replace(marks, sprites=(sprites[0], *waypoints, *sprites[1:])
                               if sprites and sprites[0][0] == "map" else
                               (*sprites, *waypoints))


@functools.lru_cache(maxsize=64)
def _square(cell: int, fill: tuple[int, int, int]) -> np.ndarray:
    """A waypoint's square as the library draws it (``_draw_waypoints``): the cell less a
    pixel each side, on a transparent cell."""
    square = np.zeros((cell, cell, 4), dtype=np.uint8)
    square[1:cell - 1, 1:cell - 1] = (*fill, 255)
    square.setflags(write=False)
    return square


def track_marks(track: Track, tick: int, *, cell: int, show_plan: bool = True) -> Marks:
    """:func:`learch.render.movie.track_image` as layers (no minimum width: the header is
    replaced by :func:`render_marks`)."""
    k = min(max(tick, 0), len(track.worlds) - 1)
    plan = track.plans[k] if show_plan and k < len(track.plans) else None
    return world_marks(track.worlds[k], title=track.label, path=track.worlds[:k], plan=plan,
                       cell=cell, note=track.note, min_width=0)


def sizes(images: Sequence[np.ndarray]) -> tuple[tuple[int, int], ...]:
    return tuple((int(i.shape[1]), int(i.shape[0])) for i in images)
