"""A world's picture as layers that a live view updates cheaply (docs/design.md §6): what
:func:`learch.render.image.render_world` draws, split into the part that stays (the map: grid,
obstacles, waypoints), small pictures moved from tick to tick (robot, agents, waypoint
numbers, collision crosses, the plan's steps, the goal arrow, the cost bars, the header) and
straight lines and dots (the trail, the perception window, the plan's path and agent
outlines).

Everything is in the picture's pixels (``x`` right, ``y`` down, as in
:class:`~learch.render.image.Layout`) and drawn by the same functions and colours as
:func:`render_world`, so the layers laid over each other show the same world. A layer is
compared by its ``key`` (hashable, what it shows); its pixels are drawn only when asked
(:meth:`Sprite.pixels`, cached by key), so a view sends a picture again only when its key
changed. Nothing here knows of viser: :mod:`learch_app.scene` puts the layers in the 3-D scene.
"""

from __future__ import annotations

import collections
import dataclasses
import functools
import math
import threading
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np
from PIL import Image, ImageDraw

from learch.core.world import World
from learch.render import image as img
from learch.render import overlays as ov

if TYPE_CHECKING:  # pragma: no cover
    from learch.render.overlays import PlanOverlay

Colour = tuple[int, int, int]
Box = tuple[int, int, int, int]
"""``(x0, y0, x1, y1)`` in picture pixels, ``x1``/``y1`` exclusive."""

LAYERS = ("map", "path", "dots", "visits", "plan-agents", "agents", "crosses", "plan-path",
          "plan-steps", "robot", "help", "window", "arrow", "numbers", "costs", "header")
"""Drawing order, bottom first (the order of :func:`render_world`)."""
TURNS = {"up": 0, "left": 1, "down": 2, "right": 3}
"""Quarter turns (counter-clockwise on screen) of the agent triangle drawn pointing up."""


def depth(layer: str) -> int:
    return LAYERS.index(layer)


@dataclasses.dataclass(frozen=True)
class Sprite:
    """A small picture (RGB or RGBA) filling ``box``, turned by ``turns`` quarter turns."""

    key: tuple
    box: Box
    layer: str
    turns: int = 0
    paint: Callable[[], np.ndarray] = dataclasses.field(compare=False, repr=False,
                                                        default=lambda: np.zeros((1, 1, 4)))

    def pixels(self) -> np.ndarray:
        return _cached(self.key, self.paint)


@dataclasses.dataclass(frozen=True)
class Lines:
    """Straight segments ``(x0, y0, x1, y1)``, one colour each, ``width`` pixels wide."""

    segments: tuple[tuple[float, float, float, float], ...]
    colours: tuple[Colour, ...]
    width: float
    layer: str


@dataclasses.dataclass(frozen=True)
class Dots:
    """Filled discs of one ``diameter`` (pixels), one colour each."""

    centres: tuple[tuple[float, float], ...]
    colours: tuple[Colour, ...]
    diameter: float
    layer: str


@dataclasses.dataclass(frozen=True)
class Marks:
    """One world's picture as layers (see the module docstring)."""

    size: tuple[int, int]
    """``(width, height)`` of the whole picture in pixels."""
    sprites: tuple[tuple[str, Sprite], ...]
    """Named slots: a view keeps one node per name and moves or repaints it."""
    lines: tuple[tuple[str, Lines], ...]
    dots: tuple[tuple[str, Dots], ...]


CACHE_BYTES = 64 * 2**20
"""Pictures drawn are kept by key up to this many bytes (the oldest go first)."""
_cache: "collections.OrderedDict[tuple, np.ndarray]" = collections.OrderedDict()
_cache_bytes = 0
_cache_lock = threading.Lock()


def _cached(key: tuple, paint: Callable[[], np.ndarray]) -> np.ndarray:
    """The picture of ``key``, drawn by ``paint`` the first time (shared by every view and
    thread: read-only)."""
    global _cache_bytes
    with _cache_lock:
        found = _cache.get(key)
        if found is not None:
            _cache.move_to_end(key)
            return found
    found = paint()
    found.setflags(write=False)
    with _cache_lock:
        if key not in _cache:
            _cache[key] = found
            _cache_bytes += found.nbytes
        while _cache_bytes > CACHE_BYTES and len(_cache) > 1:
            _cache_bytes -= _cache.popitem(last=False)[1].nbytes
    return found


# ---------------------------------------------------------------------------- painting


def _canvas(layout: img.Layout, box: Box, mode: str = "RGBA", fill=(0, 0, 0, 0)):
    """An image the size of ``box`` and the layout that draws into it as if it were the whole
    picture (cells land where they land in the picture)."""
    x0, y0, x1, y1 = box
    image = Image.new(mode, (x1 - x0, y1 - y0), fill)
    shifted = dataclasses.replace(layout, left=layout.left - x0, header=layout.header - y0)
    return image, ImageDraw.Draw(image), shifted


def _done(image: Image.Image) -> np.ndarray:
    return np.asarray(image, dtype=np.uint8).copy()


def _cells_around(layout: img.Layout, position, reach: int) -> Box:
    x0, y0, x1, y1 = layout.cell_box(position)
    pad = reach * layout.cell
    return (x0 - pad, y0 - pad, x1 + pad, y1 + pad)


def _middle(layout: img.Layout, position) -> tuple[float, float]:
    """The centre of a cell in continuous pixel coordinates (pixel ``i`` spans ``[i, i+1]``;
    :meth:`Layout.centre` counts pixel indices)."""
    cx, cy = layout.centre(position)
    return (cx + 0.5, cy + 0.5)


def _map_box(layout: img.Layout) -> Box:
    return (0, layout.header, layout.image_width, layout.image_height)


def _paint_map(world: World, layout: img.Layout) -> np.ndarray:
    image, draw, shifted = _canvas(layout, _map_box(layout), "RGB", img.BACKGROUND)
    img.draw_grid(draw, world, shifted)
    img._draw_waypoints(draw, world, shifted)
    return _done(image)


def _paint_header(world: World, layout: img.Layout, title: str, note: str) -> np.ndarray:
    box = (0, 0, layout.image_width, layout.header)
    image, draw, shifted = _canvas(layout, box, "RGB", img.BACKGROUND)
    img._draw_header(draw, world, shifted, title, note)
    return _done(image)


def _paint(layout: img.Layout, box: Box, drawing: Callable) -> np.ndarray:
    image, draw, shifted = _canvas(layout, box)
    drawing(draw, shifted)
    return _done(image)


# ---------------------------------------------------------------------------- the layers


def world_marks(world: World, *, cell: int | None = None, title: str = "", note: str = "",
                path: Sequence[World] = (), plan: "PlanOverlay | None" = None,
                min_width: int = img.MIN_WIDTH) -> Marks:
    """The layers of ``render_world(world, title=, note=, path=, plan=, cell=, min_width=)``
    (with the perception window, without the dotted ``trail``)."""
    scenario = world.scenario
    layout = img.layout_for(scenario.width, scenario.height, cell, min_width)
    sprites: list[tuple[str, Sprite]] = []
    lines: list[tuple[str, Lines]] = []
    dots: list[tuple[str, Dots]] = []
    sprites.append(("map", Sprite(
        ("map", scenario.name, scenario.obstacles.tobytes(), scenario.waypoints,
         world.waypoint_index, layout), _map_box(layout), "map",
        paint=lambda: _paint_map(world, layout))))
    header = img.header_lines(world, layout, title, note)
    sprites.append(("header", Sprite(
        ("header", tuple(tuple(line) for line in header), layout),
        (0, 0, layout.image_width, layout.header), "header",
        paint=lambda: _paint_header(world, layout, title, note))))
    _path_marks(layout, path, lines, dots, sprites)
    if plan is not None:
        _plan_marks(layout, plan, lines, sprites)
    _agent_marks(world, layout, sprites)
    _robot_marks(world, layout, lines, sprites)
    if plan is not None and plan.costs:
        costs = tuple(plan.costs.items())
        around = _cells_around(layout, plan.world.robot, 2)
        sprites.append(("costs", Sprite(
            ("costs", costs, plan.chosen, layout.cell), around, "costs",
            paint=lambda: _paint(layout, around, lambda d, s: ov.draw_costs(d, s, plan,
                                                                   labels=False)))))
    return Marks((layout.image_width, layout.image_height), tuple(sprites), tuple(lines),
                 tuple(dots))


HELP_COLOUR = (255, 140, 0)
"""The ring around a robot that asks for help (docs/design.md §8)."""


def with_help_mark(marks: Marks, world: World, *, cell: int | None = None,
                   min_width: int = img.MIN_WIDTH) -> Marks:
    """``marks`` (of ``world`` at ``cell``) with the robot ringed in orange and a ``?`` above
    it: the robot asks for help (:mod:`learch.teach.help`). A marker only: not part of
    :func:`learch.render.image.render_world`'s picture."""
    layout = img.layout_for(world.scenario.width, world.scenario.height, cell, min_width)
    x0, y0, x1, y1 = layout.cell_box(world.robot)
    pad = max(3, layout.cell // 3)
    box = (x0 - pad, y0 - pad, x1 + pad, y1 + pad)
    width = max(2, layout.cell // 8)

    def ring(draw, _layout) -> None:
        w, h = box[2] - box[0], box[3] - box[1]
        draw.ellipse((width // 2, width // 2, w - 1 - width // 2, h - 1 - width // 2),
                     outline=HELP_COLOUR + (255,), width=width)
        draw.text((w // 2, 0), "?", fill=HELP_COLOUR + (255,), anchor="mt")

    sprite = Sprite(("help", layout.cell), box, "help", paint=lambda: _paint(layout, box, ring))
    return dataclasses.replace(marks, sprites=marks.sprites + (("help", sprite),))


def _path_marks(layout, path: Sequence[World], lines, dots, sprites) -> None:
    """:func:`learch.render.overlays.draw_path` and ``draw_collisions`` as layers."""
    if not path:
        return
    horizon = max(path[-1].tick + 1, 1)
    steps = [(_middle(layout, a.robot) + _middle(layout, b.robot), ov.tick_colour(b.tick, horizon))
             for a, b in zip(path, path[1:]) if a.robot != b.robot]
    lines.append(("path", Lines(tuple(s for s, _ in steps), tuple(c for _, c in steps),
                                max(2, layout.cell // 7), "path")))
    r = max(2.0, layout.cell * 0.13)
    dots.append(("dots", Dots(tuple(_middle(layout, w.robot) for w in path),
                              tuple(ov.tick_colour(w.tick, horizon) for w in path),
                              2 * r + 1, "dots")))
    visits: dict[tuple[int, int], int] = {}
    for world in path:
        visits[world.robot] = visits.get(world.robot, 0) + 1
    for cell, count in visits.items():
        if count < 2:
            continue
        box = layout.cell_box(cell)
        sprites.append((f"visit{cell[0]}_{cell[1]}", Sprite(
            ("visits", count, layout.cell), box, "visits",
            paint=lambda box=box, cell=cell, count=count: _paint(
                layout, box, lambda d, s: ov._draw_revisits(d, s, {cell: count})))))
    for cell, avoidable in ov.collision_marks(path).items():
        box = layout.cell_box(cell)
        colour = ov.cross_colour(avoidable)
        sprites.append((f"cross{cell[0]}_{cell[1]}", Sprite(
            ("cross", avoidable, layout.cell), box, "crosses",
            paint=lambda box=box, cell=cell, colour=colour: _paint(
                layout, box, lambda d, s: ov._cross(d, s, cell, colour)))))


def _outline(box: Box, width: int) -> list[tuple[float, float, float, float]]:
    """The four sides of a Pillow ``rectangle(box, outline=, width=)`` as centre lines."""
    x0, y0, x1, y1 = box  # inclusive, as Pillow takes it
    h = width / 2
    return [(x0, y0 + h, x1 + 1, y0 + h), (x0, y1 + 1 - h, x1 + 1, y1 + 1 - h),
            (x0 + h, y0, x0 + h, y1 + 1), (x1 + 1 - h, y0, x1 + 1 - h, y1 + 1)]


def _plan_marks(layout, plan: "PlanOverlay", lines, sprites) -> None:
    """``draw_plan_agents`` and ``draw_plan_robot`` as layers."""
    steps = len(plan.worlds)
    inset = max(2, layout.cell // 4)
    width = max(1, layout.cell // 18)
    outlines, colours = [], []
    for k, world in enumerate(plan.worlds, start=1):
        colour = ov._tint(ov.PLAN_AGENT, 0.25 + 0.45 * (k - 1) / max(steps - 1, 1))
        for agent in world.agents:
            x0, y0, x1, y1 = layout.cell_box(agent.position)
            sides = _outline((x0 + inset, y0 + inset, x1 - 1 - inset, y1 - 1 - inset), width)
            outlines += sides
            colours += [colour] * len(sides)
    lines.append(("plan-agents", Lines(tuple(outlines), tuple(colours), width, "plan-agents")))
    cells = [plan.world.robot] + [w.robot for w in plan.worlds]
    dashes = [d for a, b in zip(cells, cells[1:]) if a != b
              for d in ov.dash_pieces(_middle(layout, a), _middle(layout, b),
                                      max(3, layout.cell // 5))]
    lines.append(("plan-path", Lines(tuple(dashes), (ov.PLAN_ROBOT,) * len(dashes),
                                     max(2, layout.cell // 8), "plan-path")))
    for k, world in enumerate(plan.worlds, start=1):
        box = layout.cell_box(world.robot)
        sprites.append((f"step{k}", Sprite(
            ("plan-step", k, world.collided != (), layout.cell), box, "plan-steps",
            paint=lambda box=box, k=k, world=world: _paint(
                layout, box, lambda d, s: ov.draw_plan_step(d, s, world.robot, k,
                                                            bool(world.collided))))))


def _agent_marks(world: World, layout, sprites) -> None:
    """Each agent as a triangle turned toward its next move, or a square when it stays (two
    slots, so a view shows one and hides the other instead of repainting)."""
    for agent in world.agents:
        box = layout.cell_box(agent.position)
        moving = agent.next_move != "stop"
        name = f"agent{agent.index}" + ("" if moving else "-stop")
        sprites.append((name, Sprite(
            ("agent", moving, layout.cell), box, "agents",
            turns=TURNS.get(agent.next_move, 0),
            paint=lambda box=box, moving=moving, at=agent.position: _paint(
                layout, box, lambda d, s: img._draw_agent(d, s, at, "up" if moving else "stop")))))


def _robot_marks(world: World, layout, lines, sprites) -> None:
    """The robot, the perception window, the goal arrow and the waypoint numbers."""
    box = layout.cell_box(world.robot)
    collided = world.collided != ()
    sprites.append(("robot", Sprite(
        ("robot", collided, layout.cell), box, "robot",
        paint=lambda: _paint(layout, box, lambda d, s: img._draw_robot(d, world, s)))))
    lines.append(("window", Lines(tuple(_outline(_window_box(world, layout), 2)),
                                  (img.WINDOW,) * 4, 2, "window")))
    if img.outside_window(world):
        target = world.active_waypoint
        offset = (target[0] - world.robot[0], target[1] - world.robot[1])
        around = _arrow_box(world, layout)
        sprites.append(("arrow", Sprite(
            ("arrow", offset, layout.cell), around, "arrow",
            paint=lambda: _paint(layout, around, lambda d, s: img._draw_goal_arrow(d, world, s)))))
    for i, position in enumerate(world.scenario.waypoints):
        if position == world.robot:
            continue
        cell_box = layout.cell_box(position)
        sprites.append((f"number{i}", Sprite(
            ("number", i + 1, layout.cell), cell_box, "numbers",
            paint=lambda cell_box=cell_box, i=i, position=position: _paint(
                layout, cell_box, lambda d, s: _draw_number(d, s, i + 1, position)))))


def _arrow_box(world: World, layout) -> Box:
    """A box around the robot's cell that holds the goal arrow whatever its direction (its
    tip is 2.4 cells from the cell's centre): one size, so the view repaints it in place."""
    x0, y0, x1, y1 = layout.cell_box(world.robot)
    pad = math.ceil(1.95 * layout.cell) + max(2, layout.cell // 8)
    return (x0 - pad, y0 - pad, x1 + pad, y1 + pad)


def _window_box(world: World, layout) -> Box:
    x, y = world.robot
    r = img.WINDOW_RADIUS
    lo_x, hi_x = max(0, x - r), min(layout.width - 1, x + r)
    lo_y, hi_y = max(0, y - r), min(layout.height - 1, y + r)
    left, top, _, _ = layout.cell_box((lo_x, hi_y))
    _, _, right, bottom = layout.cell_box((hi_x, lo_y))
    return (left, top, right - 1, bottom - 1)


def _draw_number(draw, layout, number: int, position) -> None:
    """One number of :func:`learch.render.image._draw_waypoint_numbers`."""
    font = img._font(max(9, int(layout.cell * 0.5)))
    cx, cy = layout.centre(position)
    draw.text((cx, cy), str(number), fill=img.OBSTACLE, font=font, anchor="mm",
              stroke_width=max(1, layout.cell // 14), stroke_fill=img.FREE)


@functools.lru_cache(maxsize=64)
def quarter_turn(turns: int) -> tuple[float, float, float, float]:
    """``wxyz`` of a picture seen right way up from ``+z``, then turned ``turns`` quarter turns
    counter-clockwise on screen."""
    half = math.pi / 4 * turns
    return (0.0, math.cos(half), math.sin(half), 0.0)


def layer_of(name: str, marks: Marks):
    """The sprite, lines or dots named ``name`` (``None`` if the picture has none)."""
    for group in (marks.sprites, marks.lines, marks.dots):
        for key, value in group:
            if key == name:
                return value
    return None
