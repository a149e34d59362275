"""The legend of the world pictures (docs/design.md §6): every mark that :mod:`learch.render.image`
and :mod:`learch.render.overlays` draw, drawn by the same functions beside its meaning."""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np
from PIL import Image, ImageDraw

from learch.render import image as img
from learch.render import overlays as ov

Draw = Callable[[ImageDraw.ImageDraw, img.Layout], None]


@dataclasses.dataclass(frozen=True)
class Entry:
    text: str
    draw: Draw


def _cell(draw: ImageDraw.ImageDraw, layout: img.Layout, fill) -> None:
    x0, y0, x1, y1 = layout.cell_box((0, 0))
    draw.rectangle((x0, y0, x1 - 1, y1 - 1), fill=fill, outline=img.GRID_LINE)


def _free(draw, layout) -> None:
    _cell(draw, layout, img.FREE)


def _waypoint(fill, number: str) -> Draw:
    def draw_it(draw, layout) -> None:
        _free(draw, layout)
        x0, y0, x1, y1 = layout.cell_box((0, 0))
        draw.rectangle((x0 + 1, y0 + 1, x1 - 2, y1 - 2), fill=fill)
        draw.text(layout.centre((0, 0)), number, fill=img.OBSTACLE, anchor="mm",
                  font=img._font(max(9, int(layout.cell * 0.5))))
    return draw_it


def _agent(move: str) -> Draw:
    def draw_it(draw, layout) -> None:
        _free(draw, layout)
        img._draw_agent(draw, layout, (0, 0), move)
    return draw_it


def _robot(collided: bool) -> Draw:
    def draw_it(draw, layout) -> None:
        _free(draw, layout)
        img.draw_robot_at(draw, layout, (0, 0), collided)
    return draw_it


def _window(draw, layout) -> None:
    _free(draw, layout)
    x0, y0, x1, y1 = layout.cell_box((0, 0))
    draw.rectangle((x0, y0, x1 - 1, y1 - 1), outline=img.WINDOW, width=2)


def _arrow(draw, layout) -> None:
    _free(draw, layout)
    x0, y0, x1, y1 = layout.cell_box((0, 0))
    cy = (y0 + y1) / 2
    draw.line((x0 + 3, cy, x1 - 8, cy), fill=img.ARROW, width=max(2, layout.cell // 8))
    draw.polygon(((x1 - 3, cy), (x1 - 10, cy - 5), (x1 - 10, cy + 5)), fill=img.ARROW)


def _ramp(draw, layout) -> None:
    x0, y0, x1, y1 = layout.cell_box((0, 0))
    width = layout.cell * 3
    for i in range(width):
        draw.line((x0 + i, y0 + 4, x0 + i, y1 - 5), fill=ov.tick_colour(i, width - 1))


def _revisit(draw, layout) -> None:
    _free(draw, layout)
    ov._draw_revisits(draw, layout, {(0, 0): 3})
    cx, cy = layout.centre((0, 0))
    r = max(2.0, layout.cell * 0.13)
    draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=ov.RAMP[2])


def _cross(draw, layout) -> None:
    _free(draw, layout)
    ov._cross(draw, layout, (0, 0))


def _cross_unavoidable(draw, layout) -> None:
    _free(draw, layout)
    ov._cross(draw, layout, (0, 0), ov.CROSS_UNAVOIDABLE)


def _plan_step(collided: bool) -> Draw:
    def draw_it(draw, layout) -> None:
        _free(draw, layout)
        ov.draw_plan_step(draw, layout, (0, 0), 2, collided)
    return draw_it


def _plan_agent(draw, layout) -> None:
    _free(draw, layout)
    inset = max(2, layout.cell // 4)
    x0, y0, x1, y1 = layout.cell_box((0, 0))
    draw.rectangle((x0 + inset, y0 + inset, x1 - 1 - inset, y1 - 1 - inset),
                   outline=ov._tint(ov.PLAN_AGENT, 0.25), width=max(1, layout.cell // 18))


def _bars(draw, layout) -> None:
    x0, y0, x1, y1 = layout.cell_box((0, 0))
    thick = max(3, layout.cell // 6)
    draw.rectangle((x0, y0 + 3, x0 + layout.cell - 4, y0 + 3 + thick), fill=ov.COST_BAR)
    draw.rectangle((x0, y1 - 4 - thick, x0 + layout.cell // 3, y1 - 4), fill=ov.COST_CHOSEN)


ENTRIES = (
    Entry("robot", _robot(False)),
    Entry("robot in a collision this tick", _robot(True)),
    Entry("agent, pointing to its next move", _agent("right")),
    Entry("agent staying this tick", _agent("stop")),
    Entry("static obstacle", lambda d, l: _cell(d, l, img.OBSTACLE)),
    Entry("active waypoint (next to reach)", _waypoint(img.WAYPOINT_ACTIVE, "3")),
    Entry("later waypoint, in order", _waypoint(img.WAYPOINT_FUTURE, "4")),
    Entry("waypoint reached", _waypoint(img.WAYPOINT_REACHED, "1")),
    Entry("edge of the 5x5 perception window", _window),
    Entry("toward the active waypoint (off the window)", _arrow),
    Entry("trail: tick 0 ... now", _ramp),
    Entry("cell visited 3 times", _revisit),
    Entry("an avoidable collision happened here", _cross),
    Entry("a collision no command escaped", _cross_unavoidable),
    Entry("plan: robot after step 2 of N", _plan_step(False)),
    Entry("plan: predicted collision", _plan_step(True)),
    Entry("plan: an agent's predicted cell", _plan_agent),
    Entry("first command's cost (green: chosen)", _bars),
)


def render_legend(width: int = 400, cell: int = 24, columns: int | None = None) -> np.ndarray:
    """The legend as an ``(H, W, 3)`` uint8 RGB array, ``columns`` of entries (two when
    ``width`` allows)."""
    font = img._font(13)
    text_width = max(font.getlength(e.text) for e in ENTRIES)
    entry_width = cell * 3 + 8 + text_width + 12
    if columns is None:
        columns = 2 if width >= 2 * entry_width else 1
    rows = -(-len(ENTRIES) // columns)
    row_height = cell + 6
    image = Image.new("RGB", (width, rows * row_height + 6), img.BACKGROUND)
    draw = ImageDraw.Draw(image)
    column_width = width // columns
    for i, entry in enumerate(ENTRIES):
        column, row = divmod(i, rows)
        left, top = column * column_width + 4, row * row_height + 4
        layout = img.Layout(width=1, height=1, cell=cell, header=top, left=left,
                            image_width=width)
        entry.draw(draw, layout)
        draw.text((left + cell * 3 + 8, top + cell / 2), entry.text, fill=img.HEADER,
                  font=font, anchor="lm")
    return np.asarray(image, dtype=np.uint8).copy()
