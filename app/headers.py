"""World headers that fit their world (docs/design.md §6): the scene's pictures are as wide as
their map, never wider, and the header's words wrap to that width.

:func:`learch.render.image.header_lines` keeps the title and scenario on one line and cuts it
with an ellipsis, and a narrow world (the 3x8 corridor) is widened to
:data:`learch.render.image.MIN_WIDTH` to hold its header: the header then stood out wider than
the world. The app's pictures (:mod:`learch_app.frames`) are drawn with no minimum width, and
:func:`fit_header` replaces the header layer of :func:`learch.render.marks.world_marks` with
one whose text wraps word by word (the font shrinks, down to :data:`MIN_FONT`, only when one
word is wider than the world), moving every other layer down by the height it adds. The
header's height depends on the title, the map's width and the cell, never on the tick, so a
world keeps its size while it plays. Exports keep the library's picture (an image file has no
canvas to fit). No viser here.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from learch.core.world import World
from learch.render import image as img
from learch.render.marks import Marks, Sprite

MIN_FONT = 9
"""Header text is never drawn smaller (pixels)."""
PAD = 8
"""Pixels of header band left and right of the text."""
SPACE = " "
GAP = "   "
"""Between two pieces of the header (the tick, the waypoints, ...)."""
WORST = ("tick 9999/9999", img.waypoints_text(8, 9), "collisions 999", img.NOTE_ROOM,
         "COLLISION")
"""The widest pieces a header of any tick may show: its height is made for them."""

Piece = tuple[str, tuple[int, int, int]]


@functools.lru_cache(maxsize=32)
def font(size: int):
    return ImageFont.load_default(size=size)


@functools.lru_cache(maxsize=4096)
def _length(text: str, size: int) -> float:
    return font(size).getlength(text)


def _cut(word: str, width: float, size: int) -> str:
    if _length(word, size) <= width:
        return word
    while word and _length(word + "…", size) > width:
        word = word[:-1]
    return word + "…"


def wrap(pieces: tuple[Piece, ...], width: float, size: int) -> list[list[Piece]]:
    """Greedy wrap, word by word, into lines at most ``width`` pixels wide: words of one piece
    are joined by a space, pieces by :data:`GAP`; a word wider than a line is cut."""
    lines: list[list[Piece]] = []
    used = 0.0
    for text, colour in pieces:
        for k, word in enumerate(text.split()):
            word = _cut(word, width, size)
            joint = SPACE if k else GAP
            length = _length(word, size)
            if lines and used + _length(joint, size) + length <= width:
                lines[-1].append((joint + word, colour))
                used += _length(joint, size) + length
            else:
                lines.append([(word, colour)])
                used = length
    return lines


def _first(title: str, scenario: str) -> tuple[Piece, ...]:
    return ((title, img.HEADER_TEXT), (scenario, img.HEADER_TEXT)) if title else \
        ((scenario, img.HEADER_TEXT),)


@functools.lru_cache(maxsize=1024)
def header_size(width: int, cell: int, title: str, scenario: str) -> tuple[int, int, int]:
    """``(font size, lines, height in pixels)`` of the header of a world ``width`` pixels wide:
    the library's size for this cell, smaller only when a word would not fit."""
    size = img.header_font_size(cell)
    words = [w for t in (title, scenario, *WORST) for w in t.split()]
    while size > MIN_FONT and max(_length(w, size) for w in words) > width - 2 * PAD:
        size -= 1
    rest = tuple((t, img.HEADER_TEXT) for t in WORST)
    lines = len(wrap(_first(title, scenario), width - 2 * PAD, size)) + \
        len(wrap(rest, width - 2 * PAD, size))
    return size, lines, lines * (size + 5) + 8


def header_pieces(world: World, title: str,
                  note: str) -> tuple[tuple[Piece, ...], tuple[Piece, ...]]:
    """The title and scenario; then the tick, waypoints, collisions, note and flag (what
    :func:`learch.render.image.header_lines` shows)."""
    scenario = world.scenario
    rest: list[Piece] = [
        (f"tick {world.tick}/{scenario.horizon}", img.HEADER_TEXT),
        (img.waypoints_text(world.waypoint_index, len(scenario.waypoints)), img.HEADER_TEXT),
        (f"collisions {world.collisions}", img.HEADER_TEXT),
    ]
    if note:
        rest.append((note, img.HEADER_TEXT))
    if world.collided:
        rest.append(("COLLISION", img.COLLISION))
    elif world.done:
        rest.append(("DONE", img.FLAG_DONE))
    elif world.timed_out:
        rest.append(("TIME UP", img.COLLISION))
    return _first(title, scenario.name), tuple(rest)


def header_lines(world: World, width: int, cell: int, title: str,
                 note: str) -> tuple[int, tuple[tuple[Piece, ...], ...]]:
    """``(font size, lines)`` of the header (cut to the lines its height holds)."""
    size, count, _ = header_size(width, cell, title, world.scenario.name)
    first, rest = header_pieces(world, title, note)
    lines = wrap(first, width - 2 * PAD, size) + wrap(rest, width - 2 * PAD, size)
    return size, tuple(tuple(line) for line in lines[:count])


def paint_header(width: int, height: int, size: int, lines) -> np.ndarray:
    image = Image.new("RGB", (width, height), img.HEADER)
    draw = ImageDraw.Draw(image)
    face = font(size)
    for row, line in enumerate(lines):
        x, y = float(PAD), 4 + row * (size + 5)
        for text, colour in line:
            draw.text((x, y), text, fill=colour, font=face)
            x += face.getlength(text)
    return np.asarray(image, dtype=np.uint8).copy()


def _moved(layer, dy: int):
    if isinstance(layer, Sprite):
        x0, y0, x1, y1 = layer.box
        return dataclasses.replace(layer, box=(x0, y0 + dy, x1, y1 + dy))
    if hasattr(layer, "segments"):
        return dataclasses.replace(layer, segments=tuple(
            (x0, y0 + dy, x1, y1 + dy) for x0, y0, x1, y1 in layer.segments))
    return dataclasses.replace(layer, centres=tuple((x, y + dy) for x, y in layer.centres))


def fit_header(marks: Marks, world: World, *, cell: int, title: str, note: str) -> Marks:
    """``marks`` (drawn with no minimum width) with a header that wraps to the world's width
    (see the module docstring)."""
    width = marks.size[0]
    layout = img.layout_for(world.scenario.width, world.scenario.height, cell, min_width=0)
    size, lines = header_lines(world, width, cell, title, note)
    height = header_size(width, cell, title, world.scenario.name)[2]
    dy = height - layout.header
    sprites = [(name, _moved(s, dy)) for name, s in marks.sprites if name != "header"]
    header = Sprite(("app-header", lines, width, height, size), (0, 0, width, height),
                    "header", paint=lambda: paint_header(width, height, size, lines))
    return Marks((width, marks.size[1] + dy), (*sprites, ("header", header)),
                 tuple((n, _moved(x, dy)) for n, x in marks.lines),
                 tuple((n, _moved(x, dy)) for n, x in marks.dots))


def picture_size(map_width: int, map_height: int, scenario: str, cell: int,
                 title: str) -> tuple[int, int]:
    """``(width, height)`` of a world's picture in the scene at this cell size."""
    width = map_width * cell
    return width, header_size(width, cell, title, scenario)[2] + map_height * cell
