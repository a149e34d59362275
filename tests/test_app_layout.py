"""The scene's layout without a browser (learch_app.frames, learch_app.headers,
learch_app.scene): Train's worlds in a grid that fits the canvas for 1 to 5 N at both window
sizes, every picture as wide as its map, headers that wrap instead of being cut."""

from __future__ import annotations

import pytest

from learch.core.scenario import bundled_names, load_scenario
from learch.core.world import initial_world
from learch.render.movie import Track
from learch_app.frames import MARGIN, TOAST_ROOM, Picture, arrange, grid_size, picture_sizes, render_marks
from learch_app.headers import header_lines, wrap

CANVASES = {"1280x800": (860, 800), "1920x1080": (1500, 1080)}
"""The scene's canvas in a window of each size (the panel takes 420 pixels)."""


def train_picture(name: str, count: int) -> Picture:
    world = initial_world(load_scenario(name))
    return Picture(tuple(Track(f"LEARCH N={n}", (world,), (None,), "plan at the start")
                         for n in range(1, count + 1)), 0)


@pytest.mark.parametrize("window", CANVASES)
@pytest.mark.parametrize("name", bundled_names())
def test_train_worlds_fit_the_canvas_for_one_to_five_n(name, window):
    width, height = CANVASES[window]
    for count in range(1, 6):
        picture = train_picture(name, count)
        cell, columns = arrange(picture, width, height)
        marks = render_marks(picture, cell)
        sizes = [m.size for m in marks]
        assert sizes == picture_sizes(picture.scenario, [t.label for t in picture.tracks], cell)
        w, h = grid_size(sizes, columns)
        assert w <= width - 2 * MARGIN and h <= height - MARGIN - TOAST_ROOM, (count, cell, columns)
        assert cell >= 10, (name, count, cell)  # a grid, not one row of tiny worlds


@pytest.mark.parametrize("name", bundled_names())
def test_headers_are_as_wide_as_their_world_and_never_cut(name):
    scenario = load_scenario(name)
    world = initial_world(scenario)
    for count in (1, 5):
        picture = train_picture(name, count)
        cell, _ = arrange(picture, *CANVASES["1280x800"])
        marks = render_marks(picture, cell)[0]
        header = dict(marks.sprites)["header"]
        assert marks.size[0] == scenario.width * cell  # no wider than the map
        assert header.box[2] - header.box[0] == marks.size[0]
        _, lines = header_lines(world, marks.size[0], cell, "LEARCH N=1", "plan at the start")
        shown = " ".join(text for line in lines for text, _ in line)
        assert "…" not in shown
        for word in ("LEARCH", "N=1", name, "tick", "collisions", "plan", "start"):
            assert word in shown.split(), (word, shown)


def test_wrap_breaks_between_words_and_cuts_only_a_word_too_long():
    lines = wrap((("LEARCH N=1", (0, 0, 0)), ("simple-dynamic", (0, 0, 0))), 110, 13)
    assert [["".join(t for t, _ in line)] for line in lines] == \
        [["LEARCH N=1"], ["simple-dynamic"]]
    (line,) = wrap((("simple-dynamic", (0, 0, 0)),), 40, 13)
    assert line[0][0].endswith("…")


def test_every_layer_moves_down_with_a_taller_header():
    """A taller header pushes the map and the robot down by the same pixels."""
    from learch.render.marks import layer_of, world_marks

    picture = train_picture("simple-dynamic", 5)
    cell, _ = arrange(picture, *CANVASES["1280x800"])
    world = picture.tracks[0].worlds[0]
    plain = world_marks(world, title="LEARCH N=1", cell=cell, min_width=0)
    fitted = render_marks(picture, cell)[0]
    dy = fitted.size[1] - plain.size[1]
    assert dy > 0
    for name in ("map", "robot"):
        a, b = layer_of(name, plain).box, layer_of(name, fitted).box
        assert b == (a[0], a[1] + dy, a[2], a[3] + dy)
    window_a, window_b = layer_of("window", plain), layer_of("window", fitted)
    assert [s[1] + dy for s in window_a.segments] == [s[1] for s in window_b.segments]
