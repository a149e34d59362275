"""Drawing a :class:`learch.core.world.World` as an RGB image (docs/design.md §1 and §6).

A pure function of the world: the same world always gives the same pixels, and nothing here
knows of viser, so it is unit-tested by reading pixel colours at known cells. What is drawn:

* a header band: the title, the scenario, the tick (``tick t/horizon``), the waypoints
  reached and the active one (``reached 4/6 waypoints, next 5``),
  the collision count, and ``COLLISION`` / ``DONE`` / ``TIME UP`` flags;
* the grid: free cells, static obstacles, grid lines;
* waypoints numbered in order: reached ones grey, the active one gold, later ones green;
* moving agents as triangles pointing to their next move, squares when they stay;
* the robot as a cyan disc, with a red ring on a tick where it collided;
* the 5x5 perception window (docs/design.md §2) outlined in blue;
* an arrow from the robot toward the active waypoint when that lies outside the window;
* optionally the robot's trail (its earlier cells) as small dots, or (``path``, the earlier
  worlds) a trail coloured by tick with revisits counted and collisions marked where they
  happened, and (``plan``) a policy's predicted N-step plan with the cost of each first
  command (both drawn by :mod:`learch.render.overlays`).

Waypoint numbers are written last, with a light outline, so no trail hides them. The header
wraps its words into as many lines as the image's width needs (:func:`header_lines`), so that
narrow worlds (the 3x8 corridor) show all of it.

Pixel geometry lives in :class:`Layout`: cell ``(x, y)`` (``y`` counted from the bottom) is the
square ``layout.cell_box((x, y))``; row ``y = 0`` is drawn at the bottom of the image.
"""

from __future__ import annotations

import dataclasses
import functools
import io
import math
from typing import TYPE_CHECKING, Iterable, Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from learch.core.world import DELTAS, Position, World

if TYPE_CHECKING:  # pragma: no cover
    from learch.render.overlays import PlanOverlay


BACKGROUND = (255, 255, 255)
FREE = (246, 246, 242)
GRID_LINE = (214, 214, 208)
OBSTACLE = (58, 60, 72)
WAYPOINT_FUTURE = (150, 210, 150)
WAYPOINT_ACTIVE = (255, 190, 0)
WAYPOINT_REACHED = (205, 205, 205)
AGENT = (232, 96, 44)
ROBOT = (0, 200, 225)
"""Cyan."""
WINDOW = (40, 100, 255)
ARROW = (200, 0, 190)
COLLISION = (225, 0, 0)
TRAIL = (120, 170, 190)
HEADER = (36, 38, 48)
HEADER_TEXT = (240, 240, 240)
FLAG_DONE = (90, 220, 110)

WINDOW_RADIUS = 2
"""The perception window is (2r + 1) x (2r + 1) = 5x5 cells centred on the robot."""
MIN_WIDTH = 300
"""Narrow worlds (the 3x8 corridor) are centred on a canvas this wide, to fit the header."""


def waypoints_text(reached: int, total: int) -> str:
    """``reached 4/6 waypoints, next 5``: how many are reached, and which one is active (the
    world header and the figures use the same words, so they cannot seem to disagree)."""
    if reached >= total:
        return f"reached {total}/{total} waypoints"
    return f"reached {reached}/{total} waypoints, next {reached + 1}"


@dataclasses.dataclass(frozen=True)
class Layout:
    """Where each cell of a ``width`` x ``height`` world lands in the image."""

    width: int
    height: int
    cell: int
    header: int
    left: int
    """Pixel column of the map's left edge (the map is centred on narrow worlds)."""
    image_width: int
    font_size: int = 13
    """Size of the header's text (it grows with the cell, so big pictures stay readable)."""
    lines: int = 2
    """Lines of text in the header band."""

    @property
    def image_height(self) -> int:
        return self.header + self.height * self.cell

    @property
    def line_height(self) -> int:
        return self.font_size + 5

    def cell_box(self, position: Position) -> tuple[int, int, int, int]:
        """``(x0, y0, x1, y1)`` pixel box of a cell, ``x1``/``y1`` exclusive."""
        x, y = position
        x0 = self.left + x * self.cell
        y0 = self.header + (self.height - 1 - y) * self.cell
        return (x0, y0, x0 + self.cell, y0 + self.cell)

    def centre(self, position: Position) -> tuple[float, float]:
        x0, y0, x1, y1 = self.cell_box(position)
        return ((x0 + x1 - 1) / 2, (y0 + y1 - 1) / 2)


def default_cell(width: int, height: int) -> int:
    """A cell size that makes the map about 560 pixels on its long side (12 to 40)."""
    return max(12, min(40, 560 // max(width, height)))


def header_font_size(cell: int) -> int:
    """13 points up to 30-pixel cells, growing with bigger cells up to 22."""
    return max(13, min(22, round(cell * 0.42)))


NOTE_ROOM = "x" * 14
"""The header keeps room for a note this long (``no model yet``, ``episode over``)."""


def layout_for(width: int, height: int, cell: int | None = None,
               min_width: int = MIN_WIDTH) -> Layout:
    """The layout of a ``width`` x ``height`` world; the header has as many lines as its
    longest possible words need at this width (so every tick of a world has the same size)."""
    cell = default_cell(width, height) if cell is None else int(cell)
    image_width = max(width * cell, min_width)
    size = header_font_size(cell)
    worst = ["tick 9999/9999", waypoints_text(8, 9), "collisions 999", NOTE_ROOM, "COLLISION"]
    lines = 1 + len(_wrap([(text, HEADER_TEXT) for text in worst], image_width - 16, size))
    header = lines * (size + 5) + 8
    return Layout(width=width, height=height, cell=cell, header=header,
                  left=(image_width - width * cell) // 2, image_width=image_width,
                  font_size=size, lines=lines)


@functools.lru_cache(maxsize=16)
def _font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    return ImageFont.load_default(size=size)


Segment = tuple[str, tuple[int, int, int]]
"""A run of header text and its colour."""
GAP = "   "


def _wrap(segments: Sequence[Segment], width: float, size: int) -> list[list[Segment]]:
    """Greedy wrap of segments into lines at most ``width`` pixels wide (a segment is never
    split; one wider than a line is cut with an ellipsis)."""
    font = _font(size)
    lines: list[list[Segment]] = []
    used = 0.0
    for text, colour in segments:
        text = _fit(text, width, font)
        length = font.getlength(text)
        if lines and used + font.getlength(GAP) + length <= width:
            lines[-1].append((text, colour))
            used += font.getlength(GAP) + length
        else:
            lines.append([(text, colour)])
            used = length
    return lines


def _fit(text: str, width: float, font) -> str:
    if font.getlength(text) <= width:
        return text
    while text and font.getlength(text + "…") > width:
        text = text[:-1]
    return text + "…"


def header_lines(world: World, layout: Layout, title: str = "",
                 note: str = "") -> list[list[Segment]]:
    """The header's text, line by line: the title and scenario first, then the tick, the
    waypoints, the collisions, the note and the flag, wrapped to the image's width."""
    scenario = world.scenario
    first = f"{title}  ·  {scenario.name}" if title else scenario.name
    rest: list[Segment] = [
        (f"tick {world.tick}/{scenario.horizon}", HEADER_TEXT),
        (waypoints_text(world.waypoint_index, len(scenario.waypoints)), HEADER_TEXT),
        (f"collisions {world.collisions}", HEADER_TEXT),
    ]
    if note:
        rest.append((note, HEADER_TEXT))
    flag = _flag(world)
    if flag is not None:
        rest.append(flag)
    width = layout.image_width - 16
    lines = _wrap([(first, HEADER_TEXT)], width, layout.font_size)
    lines += _wrap(rest, width, layout.font_size)
    return lines[: layout.lines]


def _flag(world: World) -> Segment | None:
    if world.collided:
        return ("COLLISION", COLLISION)
    if world.done:
        return ("DONE", FLAG_DONE)
    if world.timed_out:
        return ("TIME UP", COLLISION)
    return None


def render_world(
    world: World,
    *,
    cell: int | None = None,
    title: str = "",
    window: bool = True,
    trail: Iterable[Position] = (),
    note: str = "",
    path: Sequence[World] = (),
    plan: "PlanOverlay | None" = None,
    min_width: int = MIN_WIDTH,
) -> np.ndarray:
    """The world as an ``(H, W, 3)`` uint8 RGB array.

    ``title`` starts the header (e.g. the policy's name); ``note`` is appended to its second
    line (e.g. ``paused``); ``trail`` lists earlier robot cells to mark with dots; ``path``
    (the episode's earlier worlds, oldest first) draws the trail coloured by tick instead,
    with revisits and collisions; ``plan`` draws a policy's predicted plan
    (:func:`learch.render.overlays.plan_overlay`). ``min_width`` widens a narrow world's
    canvas.
    """
    from learch.render import overlays

    scenario = world.scenario
    layout = layout_for(scenario.width, scenario.height, cell, min_width)
    image = Image.new("RGB", (layout.image_width, layout.image_height), BACKGROUND)
    draw = ImageDraw.Draw(image)
    _draw_header(draw, world, layout, title, note)
    draw_grid(draw, world, layout)
    _draw_waypoints(draw, world, layout)
    _draw_trail(draw, layout, trail)
    overlays.draw_path(draw, layout, path)
    if plan is not None:
        overlays.draw_plan_agents(draw, layout, plan)
    for agent in world.agents:
        _draw_agent(draw, layout, agent.position, agent.next_move)
    overlays.draw_collisions(draw, layout, path)
    if plan is not None:
        overlays.draw_plan_robot(draw, layout, plan)
    _draw_robot(draw, world, layout)
    if window:
        _draw_window(draw, world, layout)
    _draw_goal_arrow(draw, world, layout)
    _draw_waypoint_numbers(draw, world, layout)
    if plan is not None:
        overlays.draw_costs(draw, layout, plan)
    return np.asarray(image, dtype=np.uint8).copy()


def side_by_side(images: Sequence[np.ndarray], gap: int = 10) -> np.ndarray:
    """Images next to each other, top-aligned, on a white background."""
    height = max(image.shape[0] for image in images)
    width = sum(image.shape[1] for image in images) + gap * (len(images) - 1)
    canvas = np.full((height, width, 3), 255, dtype=np.uint8)
    x = 0
    for image in images:
        canvas[: image.shape[0], x : x + image.shape[1]] = image
        x += image.shape[1] + gap
    return canvas


def to_png(image: np.ndarray) -> bytes:
    """The PNG encoding of an RGB image (as drawn by :func:`render_world`)."""
    buffer = io.BytesIO()
    pixels = np.ascontiguousarray(image, dtype=np.uint8)
    if pixels.ndim != 3 or pixels.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) RGB image, got shape {pixels.shape}")
    Image.fromarray(pixels).save(buffer, format="PNG")
    return buffer.getvalue()


# --------------------------------------------------------------------------------------------


def _draw_header(draw: ImageDraw.ImageDraw, world: World, layout: Layout, title: str,
                 note: str) -> None:
    draw.rectangle((0, 0, layout.image_width - 1, layout.header - 1), fill=HEADER)
    font = _font(layout.font_size)
    gap = font.getlength(GAP)
    for row, line in enumerate(header_lines(world, layout, title, note)):
        x, y = 8.0, 4 + row * layout.line_height
        for text, colour in line:
            draw.text((x, y), text, fill=colour, font=font)
            x += font.getlength(text) + gap


def draw_grid(draw: ImageDraw.ImageDraw, world: World, layout: Layout) -> None:
    obstacles = world.scenario.obstacles
    for y in range(layout.height):
        for x in range(layout.width):
            x0, y0, x1, y1 = layout.cell_box((x, y))
            fill = OBSTACLE if obstacles[y, x] else FREE
            draw.rectangle((x0, y0, x1 - 1, y1 - 1), fill=fill, outline=GRID_LINE)


def _draw_waypoints(draw: ImageDraw.ImageDraw, world: World, layout: Layout) -> None:
    for i, position in enumerate(world.scenario.waypoints):
        if i < world.waypoint_index:
            fill = WAYPOINT_REACHED
        elif i == world.waypoint_index:
            fill = WAYPOINT_ACTIVE
        else:
            fill = WAYPOINT_FUTURE
        x0, y0, x1, y1 = layout.cell_box(position)
        draw.rectangle((x0 + 1, y0 + 1, x1 - 2, y1 - 2), fill=fill)


def _draw_waypoint_numbers(draw: ImageDraw.ImageDraw, world: World, layout: Layout) -> None:
    """The numbers on top of everything but the robot, outlined so that a trail or a plan
    crossing a waypoint leaves its number readable."""
    font = _font(max(9, int(layout.cell * 0.5)))
    for i, position in enumerate(world.scenario.waypoints):
        if position == world.robot:
            continue
        cx, cy = layout.centre(position)
        draw.text((cx, cy), str(i + 1), fill=OBSTACLE, font=font, anchor="mm",
                  stroke_width=max(1, layout.cell // 14), stroke_fill=FREE)


def _draw_trail(draw: ImageDraw.ImageDraw, layout: Layout, trail: Iterable[Position]) -> None:
    r = max(1.5, layout.cell * 0.1)
    for position in trail:
        cx, cy = layout.centre(position)
        draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=TRAIL)


def _draw_agent(draw: ImageDraw.ImageDraw, layout: Layout, position: Position,
                next_move: str) -> None:
    cx, cy = layout.centre(position)
    half = layout.cell * 0.38
    if next_move == "stop":
        draw.rectangle((cx - half, cy - half, cx + half, cy + half), fill=AGENT)
        return
    dx, dy = DELTAS[next_move]
    ux, uy = dx, -dy  # image rows grow downwards
    px, py = -uy, ux  # perpendicular
    tip = (cx + ux * half * 1.1, cy + uy * half * 1.1)
    base = (cx - ux * half * 0.9, cy - uy * half * 0.9)
    left = (base[0] + px * half, base[1] + py * half)
    right = (base[0] - px * half, base[1] - py * half)
    draw.polygon((tip, left, right), fill=AGENT)


def _draw_robot(draw: ImageDraw.ImageDraw, world: World, layout: Layout) -> None:
    draw_robot_at(draw, layout, world.robot, bool(world.collided))


def draw_robot_at(draw: ImageDraw.ImageDraw, layout: Layout, cell: Position,
                  collided: bool) -> None:
    """The robot on ``cell``, framed red in a collision."""
    cx, cy = layout.centre(cell)
    r = layout.cell * 0.36
    draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=ROBOT, outline=OBSTACLE)
    if collided:
        x0, y0, x1, y1 = layout.cell_box(cell)
        width = max(2, layout.cell // 10)
        draw.rectangle((x0, y0, x1 - 1, y1 - 1), outline=COLLISION, width=width)


def _draw_window(draw: ImageDraw.ImageDraw, world: World, layout: Layout) -> None:
    x, y = world.robot
    lo_x, hi_x = max(0, x - WINDOW_RADIUS), min(layout.width - 1, x + WINDOW_RADIUS)
    lo_y, hi_y = max(0, y - WINDOW_RADIUS), min(layout.height - 1, y + WINDOW_RADIUS)
    left, top, _, _ = layout.cell_box((lo_x, hi_y))
    _, _, right, bottom = layout.cell_box((hi_x, lo_y))
    draw.rectangle((left, top, right - 1, bottom - 1), outline=WINDOW, width=2)


def outside_window(world: World) -> bool:
    """Whether the active waypoint lies outside the 5x5 perception window."""
    target = world.active_waypoint
    if target is None:
        return False
    dx, dy = target[0] - world.robot[0], target[1] - world.robot[1]
    return max(abs(dx), abs(dy)) > WINDOW_RADIUS


def _draw_goal_arrow(draw: ImageDraw.ImageDraw, world: World, layout: Layout) -> None:
    if not outside_window(world):
        return
    target = world.active_waypoint
    dx, dy = target[0] - world.robot[0], -(target[1] - world.robot[1])
    length = math.hypot(dx, dy)
    ux, uy = dx / length, dy / length
    cx, cy = layout.centre(world.robot)
    start = (cx + ux * layout.cell * 0.5, cy + uy * layout.cell * 0.5)
    end = (cx + ux * layout.cell * 2.4, cy + uy * layout.cell * 2.4)
    width = max(2, layout.cell // 8)
    draw.line((start, end), fill=ARROW, width=width)
    head = layout.cell * 0.45
    px, py = -uy, ux
    back = (end[0] - ux * head, end[1] - uy * head)
    draw.polygon(
        (end, (back[0] + px * head * 0.6, back[1] + py * head * 0.6),
         (back[0] - px * head * 0.6, back[1] - py * head * 0.6)),
        fill=ARROW,
    )
