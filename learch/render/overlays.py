"""What an episode and a policy add to the picture of a world (docs/design.md §3 acting, §5, §6).

* **The trail that tells time** (:func:`draw_path`): the robot's earlier cells joined in
  order, each step coloured by its tick on one ramp from tick 0 (yellow-green) to the
  current tick (deep purple), so two pictures at the same tick agree on what a colour means
  (Compare's two sides always are); a cell
  the robot stood on more than once carries its count (``3``); a collision is a cross on
  the cell where it happened: red when it was avoidable (a valid command at the tick before
  escaped it), grey when none did.
* **The plan** (:class:`PlanOverlay`, from :func:`plan_overlay`): the N-step command
  sequence a LEARCH policy chose at this tick (receding horizon: only the first command is
  executed), drawn as the robot's predicted cells joined by a dashed line and numbered
  ``1..N``; the agents' predicted cells over those steps as outlines fading with the step; a
  predicted collision ringed in red; and around the robot one bar per valid first command,
  as long as that command's best sequence cost ``C = exp(S)`` relative to the dearest (the
  chosen command's bar is green), with the cost written beside it when it can be 11 pixels
  or more (never in the app's live scene, whose panel lists the costs).

The predicted worlds come from :func:`learch.core.world.step` applied to the plan's commands:
the world model the learner plans with (scripted agents replay their scripts).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import TYPE_CHECKING, Mapping, Sequence

from PIL import ImageDraw, ImageFont

from learch.core.world import DELTAS, World, avoidable_at, step

if TYPE_CHECKING:  # pragma: no cover
    from learch.render.image import Layout

RAMP = ((190, 215, 30), (94, 201, 98), (33, 145, 140), (59, 82, 139), (68, 1, 84))
"""Tick colours, first tick to the current one (viridis: recent ticks are dark)."""
REVISIT_TEXT = (20, 20, 20)
REVISIT_HALO = (255, 255, 255)
CROSS = (225, 0, 0)
"""An avoidable collision's cross."""
CROSS_UNAVOIDABLE = (120, 120, 120)
"""A collision no valid command escaped (an agent ran into the robot wherever it went)."""
PLAN_ROBOT = (0, 120, 150)
"""The robot's predicted path: a darker cyan than the robot."""
PLAN_AGENT = (232, 96, 44)
PLAN_COLLISION = (225, 0, 0)
COST_BAR = (150, 120, 200)
COST_CHOSEN = (40, 170, 70)
COST_TEXT = (30, 30, 30)
COST_LABEL_MIN = 11
"""The smallest cost label drawn (pixels): smaller ones were unreadable (issue 18, item 4)."""


@functools.lru_cache(maxsize=16)
def _font(size: int):
    return ImageFont.load_default(size=size)


def tick_colour(tick: int, horizon: int) -> tuple[int, int, int]:
    """The trail colour of ``tick`` (0 .. ``horizon``), interpolated along :data:`RAMP`."""
    t = min(max(tick / max(horizon, 1), 0.0), 1.0) * (len(RAMP) - 1)
    i = min(int(t), len(RAMP) - 2)
    f = t - i
    a, b = RAMP[i], RAMP[i + 1]
    return tuple(round(a[k] + (b[k] - a[k]) * f) for k in range(3))


@dataclasses.dataclass(frozen=True)
class PlanOverlay:
    """A policy's plan at one world, ready to draw."""

    world: World
    """The world the plan starts from (the one on screen)."""
    commands: tuple[str, ...]
    """The chosen N-step sequence."""
    worlds: tuple[World, ...]
    """The predicted worlds after steps ``1..N`` (``len(commands)`` of them)."""
    costs: Mapping[str, float]
    """Best sequence cost of each valid first command (``Plan.first_command_costs``)."""

    @property
    def chosen(self) -> str:
        return self.commands[0]


def plan_overlay(world: World, commands: Sequence[str],
                 costs: Mapping[str, float]) -> PlanOverlay:
    """Predict the worlds of ``commands`` from ``world`` (stopping at the end of an episode)."""
    worlds: list[World] = []
    current = world
    for command in commands:
        if current.over and worlds:
            break
        current = step(current, command)
        worlds.append(current)
    return PlanOverlay(world, tuple(commands[: len(worlds)]), tuple(worlds), dict(costs))


# ---------------------------------------------------------------------------- the trail


def draw_path(draw: ImageDraw.ImageDraw, layout: "Layout", path: Sequence[World]) -> None:
    """The trail of ``path`` (earlier worlds, oldest first): see the module docstring."""
    if not path:
        return
    horizon = max(path[-1].tick + 1, 1)
    width = max(2, layout.cell // 7)
    for before, after in zip(path, path[1:]):
        if before.robot != after.robot:
            draw.line((layout.centre(before.robot), layout.centre(after.robot)),
                      fill=tick_colour(after.tick, horizon), width=width)
    r = max(2.0, layout.cell * 0.13)
    visits: dict[tuple[int, int], int] = {}
    for world in path:
        visits[world.robot] = visits.get(world.robot, 0) + 1
        cx, cy = layout.centre(world.robot)
        draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=tick_colour(world.tick, horizon))
    _draw_revisits(draw, layout, visits)


def collision_marks(path: Sequence[World]) -> dict[tuple[int, int], bool]:
    """Cell -> whether a collision there was avoidable (some valid command at the tick before
    escaped it, :func:`learch.core.world.avoidable_at`), for every cell of ``path`` where the
    robot collided; one avoidable collision makes the cell's mark avoidable."""
    marks: dict[tuple[int, int], bool] = {}
    for before, after in zip(path, path[1:]):
        if after.collided:
            marks[after.robot] = marks.get(after.robot, False) or avoidable_at(before, after) > 0
    if path and path[0].collided:
        marks.setdefault(path[0].robot, False)
    return marks


def cross_colour(avoidable: bool) -> tuple[int, int, int]:
    return CROSS if avoidable else CROSS_UNAVOIDABLE


def draw_collisions(draw: ImageDraw.ImageDraw, layout: "Layout", path: Sequence[World]) -> None:
    """A cross where each earlier collision happened (over the agents, which may still stand
    there): red where it was avoidable, grey where no command escaped it."""
    for cell, avoidable in collision_marks(path).items():
        _cross(draw, layout, cell, cross_colour(avoidable))


def _draw_revisits(draw: ImageDraw.ImageDraw, layout: "Layout",
                   visits: Mapping[tuple[int, int], int]) -> None:
    font = _font(max(8, int(layout.cell * 0.32)))
    for cell, count in visits.items():
        if count < 2:
            continue
        x0, y0, x1, y1 = layout.cell_box(cell)
        draw.text((x1 - 2, y0 + 1), str(count), fill=REVISIT_TEXT, font=font, anchor="ra",
                  stroke_width=1, stroke_fill=REVISIT_HALO)


def _cross(draw: ImageDraw.ImageDraw, layout: "Layout", cell, colour=CROSS) -> None:
    x0, y0, x1, y1 = layout.cell_box(cell)
    inset = max(2, layout.cell // 6)
    width = max(2, layout.cell // 9)
    draw.line((x0 + inset, y0 + inset, x1 - 1 - inset, y1 - 1 - inset), fill=colour, width=width)
    draw.line((x0 + inset, y1 - 1 - inset, x1 - 1 - inset, y0 + inset), fill=colour, width=width)


# ---------------------------------------------------------------------------- the plan


def _tint(colour, amount: float) -> tuple[int, int, int]:
    """``colour`` mixed with white (``amount`` 0: the colour, 1: white)."""
    return tuple(round(c + (255 - c) * amount) for c in colour)


def draw_plan_agents(draw: ImageDraw.ImageDraw, layout: "Layout", plan: PlanOverlay) -> None:
    """The agents' predicted cells over the plan's steps, fading with the step."""
    steps = len(plan.worlds)
    inset = max(2, layout.cell // 4)
    for k, world in enumerate(plan.worlds, start=1):
        colour = _tint(PLAN_AGENT, 0.25 + 0.45 * (k - 1) / max(steps - 1, 1))
        for agent in world.agents:
            x0, y0, x1, y1 = layout.cell_box(agent.position)
            draw.rectangle((x0 + inset, y0 + inset, x1 - 1 - inset, y1 - 1 - inset),
                           outline=colour, width=max(1, layout.cell // 18))


def draw_plan_robot(draw: ImageDraw.ImageDraw, layout: "Layout", plan: PlanOverlay) -> None:
    """The robot's predicted cells, joined by a dashed line from the robot and numbered."""
    cells = [plan.world.robot] + [w.robot for w in plan.worlds]
    width = max(2, layout.cell // 8)
    for a, b in zip(cells, cells[1:]):
        if a != b:
            _dashed(draw, layout.centre(a), layout.centre(b), PLAN_ROBOT, width,
                    max(3, layout.cell // 5))
    for k, world in enumerate(plan.worlds, start=1):
        draw_plan_step(draw, layout, world.robot, k, bool(world.collided))


def draw_plan_step(draw: ImageDraw.ImageDraw, layout: "Layout", cell, k: int,
                   collided: bool) -> None:
    """Step ``k`` of a plan: a numbered circle on ``cell``, ringed red on a predicted
    collision."""
    cx, cy = layout.centre(cell)
    r = layout.cell * 0.22
    outline = PLAN_COLLISION if collided else PLAN_ROBOT
    draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=(255, 255, 255), outline=outline,
                 width=max(1, layout.cell // 12))
    draw.text((cx, cy), str(k), fill=PLAN_ROBOT, font=_font(max(8, int(layout.cell * 0.34))),
              anchor="mm")
    if collided:
        x0, y0, x1, y1 = layout.cell_box(cell)
        draw.ellipse((x0, y0, x1 - 1, y1 - 1), outline=PLAN_COLLISION,
                     width=max(2, layout.cell // 10))


def dash_pieces(start, end, dash: int) -> list[tuple[float, float, float, float]]:
    """The pieces of a dashed line from ``start`` to ``end``: ``dash`` long, ``dash`` apart."""
    length = math.hypot(end[0] - start[0], end[1] - start[1])
    if length == 0:
        return []
    ux, uy = (end[0] - start[0]) / length, (end[1] - start[1]) / length
    pieces, at = [], 0.0
    while at < length:
        stop = min(at + dash, length)
        pieces.append((start[0] + ux * at, start[1] + uy * at, start[0] + ux * stop,
                       start[1] + uy * stop))
        at += 2 * dash
    return pieces


def _dashed(draw: ImageDraw.ImageDraw, start, end, colour, width: int, dash: int) -> None:
    for piece in dash_pieces(start, end, dash):
        draw.line(piece, fill=colour, width=width)


def draw_costs(draw: ImageDraw.ImageDraw, layout: "Layout", plan: PlanOverlay,
               labels: bool = True) -> None:
    """One bar per valid first command on the robot cell's side it leads to (``stop``: along
    the cell's bottom edge), as long as its cost relative to the dearest; the chosen one green.
    With ``labels``, each cost is written beside its bar when the text can be at least
    :data:`COST_LABEL_MIN` pixels, except ``stop``'s, which would sit on the robot (the app
    lists the costs in its panel instead: docs/design.md §6)."""
    if not plan.costs:
        return
    dearest = max(plan.costs.values()) or 1.0
    x0, y0, x1, y1 = layout.cell_box(plan.world.robot)
    cell = layout.cell
    thick = max(3, cell // 6)
    size = int(cell * 0.28)
    font = _font(max(COST_LABEL_MIN, size))
    labels = labels and size >= COST_LABEL_MIN
    for command, cost in plan.costs.items():
        share = max(0.08, min(1.0, cost / dearest if math.isfinite(cost) else 1.0))
        colour = COST_CHOSEN if command == plan.chosen else COST_BAR
        box, anchor, where = _bar_box(command, share, (x0, y0, x1, y1), cell, thick)
        draw.rectangle(box, fill=colour, outline=(255, 255, 255))
        if labels and command != "stop":
            draw.text(where, f"{cost:.2g}", fill=COST_TEXT, font=font, anchor=anchor,
                      stroke_width=1, stroke_fill=(255, 255, 255))


def _bar_box(command: str, share: float, cell_box, cell: int, thick: int):
    """The bar's box, the anchor and position of its label, for one first command."""
    x0, y0, x1, y1 = cell_box
    length = max(2, round(share * (cell - 4)))
    dx, dy = DELTAS[command]
    if dy == 1:  # up: a horizontal bar inside the cell above, along its bottom edge
        box = (x0 + 2, y0 - thick, x0 + 2 + length, y0 - 1)
        return box, "ls", (x0 + 2, y0 - thick - 1)
    if dy == -1:
        box = (x0 + 2, y1, x0 + 2 + length, y1 + thick - 1)
        return box, "la", (x0 + 2, y1 + thick)
    if dx == -1:  # left: a vertical bar inside the cell to the left, along its right edge
        box = (x0 - thick, y1 - 2 - length, x0 - 1, y1 - 2)
        return box, "rs", (x0 - thick - 1, y1 - 2)
    if dx == 1:
        box = (x1, y1 - 2 - length, x1 + thick - 1, y1 - 2)
        return box, "ls", (x1 + thick + 1, y1 - 2)
    box = (x0 + 2, y1 - thick, x0 + 2 + length, y1 - 1)  # stop: inside the robot's own cell
    return box, "ld", (x0 + 2, y1 - thick - 1)
