"""What the pictures add to a world: a header that fits narrow worlds, trails that tell time,
the plan of a policy, the legend, and replays as movies (learch.render)."""

from __future__ import annotations

import io

import numpy as np
import pytest
from small_worlds import DEAD_END

from learch.core.scenario import load_scenario, parse_scenario
from learch.core.world import initial_world, rollout, step
from learch.render import image as render
from learch.render import overlays
from learch.render.legend import ENTRIES, render_legend
from learch.render.movie import Track, encode_movie, frame_count, replay_frames

ROOM = """
name: room
map: |
  ......
  ......
  ......
  ......
robot: [0, 0]
waypoints: [[2, 0], [5, 3]]
horizon: 40
agents:
  - {name: crasher, start: [2, 1], motion: {type: script, moves: DSSSSSSS}}
"""


@pytest.fixture(scope="module")
def room():
    return parse_scenario(ROOM)


def colour_mask(image, colour):
    return (image == np.array(colour, dtype=np.uint8)).all(axis=2)


def in_cell(image, layout, cell, colour) -> int:
    x0, y0, x1, y1 = layout.cell_box(cell)
    return int(colour_mask(image[y0:y1, x0:x1], colour).sum())


# ------------------------------------------------------------------------------ header


@pytest.mark.parametrize("name", ["simple-dynamic", "simple-static", "complex"])
def test_header_shows_every_word_within_the_image(name):
    """Regression: over the 3x8 corridor the header's second line ran off the image."""
    scenario = load_scenario(name)
    world = rollout(initial_world(scenario), ["stop"] * 3)[-1]
    layout = render.layout_for(scenario.width, scenario.height)
    lines = render.header_lines(world, layout, title="LEARCH N=5", note="no model yet")
    words = [text for line in lines for text, _ in line]
    assert any("tick 3/" in w for w in words) and "no model yet" in words
    assert any(w.startswith("reached 0/") for w in words) and "collisions 0" in words
    assert not any(w.endswith("…") for w in words)
    font = render._font(layout.font_size)
    for line in lines:
        width = sum(font.getlength(t) for t, _ in line) + font.getlength(render.GAP) * (
            len(line) - 1)
        assert 8 + width <= layout.image_width
    image = render.render_world(world, title="LEARCH N=5", note="no model yet")
    assert image.shape[0] == layout.image_height
    # the text stops before the right edge: the last columns are header colour only
    assert colour_mask(image[: layout.header, -6:], render.HEADER).all()


def test_narrow_world_header_has_more_lines_than_a_wide_one():
    narrow = render.layout_for(3, 8)
    wide = render.layout_for(25, 18, 36)
    assert narrow.lines > wide.lines == 2
    assert narrow.header > wide.header - 1


# ------------------------------------------------------------------------------ the trail


def test_trail_is_coloured_by_tick(room):
    worlds = rollout(initial_world(room), ["up", "up", "right", "right", "right"])
    layout = render.layout_for(room.width, room.height, 30)
    image = render.render_world(worlds[-1], cell=30, path=worlds[:-1], window=False)
    now = worlds[-1].tick  # the ramp ends at the tick shown
    first = overlays.tick_colour(0, now)
    later = overlays.tick_colour(3, now)
    assert first != later
    assert in_cell(image, layout, (0, 0), first) > 0  # the start, tick 0
    assert in_cell(image, layout, (1, 2), later) > 0  # reached at tick 3
    assert in_cell(image, layout, (0, 0), later) == 0


def test_revisits_are_counted_and_collisions_crossed_where_they_happened(room):
    # the crasher comes down to (2, 0) and stays: the robot walks into it, then leaves
    worlds = rollout(initial_world(room), ["right", "right", "left", "up", "stop"])
    hits = [w for w in worlds if w.collided]
    assert hits and not worlds[-1].collided and worlds[-1].robot != hits[0].robot
    layout = render.layout_for(room.width, room.height, 30)
    with_path = render.render_world(worlds[-1], cell=30, path=worlds[:-1], window=False)
    without = render.render_world(worlds[-1], cell=30, window=False)
    assert in_cell(with_path, layout, hits[0].robot, overlays.CROSS) > 0
    assert in_cell(without, layout, hits[0].robot, overlays.CROSS) == 0
    visits = [w.robot for w in worlds[:-1]].count((1, 0))
    assert visits == 2  # there at ticks 1 and 3
    x0, y0, x1, y1 = layout.cell_box((1, 0))  # the count is written in the top-right corner
    def dark(image):
        return (image[y0:y0 + 14, x1 - 12:x1].max(axis=2) < 110).any()

    assert dark(with_path) and not dark(without)


def test_trail_leaves_waypoint_numbers_readable():
    """Regression: trail dots hid the numbers of reached waypoints."""
    room = parse_scenario(ROOM.split("agents:")[0])
    worlds = rollout(initial_world(room), ["right", "right", "right"])  # over waypoint 1
    assert worlds[-1].waypoint_index == 1 and worlds[-1].robot != (2, 0)
    layout = render.layout_for(room.width, room.height, 30)
    image = render.render_world(worlds[-1], cell=30, path=worlds[:-1], window=False)
    plain = render.render_world(worlds[-1], cell=30, window=False)
    x0, y0, x1, y1 = layout.cell_box((2, 0))
    digit = colour_mask(plain[y0:y1, x0:x1], render.OBSTACLE)
    assert digit.sum() > 0
    assert colour_mask(image[y0:y1, x0:x1], render.OBSTACLE)[digit].all()  # drawn on top
    assert in_cell(image, layout, (2, 0), overlays.tick_colour(2, 3)) > 0  # the trail is there


# ------------------------------------------------------------------------------ the plan


def test_plan_overlay_predicts_by_stepping_the_world(room):
    world = initial_world(room)
    plan = overlays.plan_overlay(world, ("up", "right", "right"),
                                 {"up": 0.5, "right": 0.2, "stop": 0.9})
    assert [w.robot for w in plan.worlds] == [(0, 1), (1, 1), (2, 1)]
    assert plan.worlds == tuple(rollout(world, ["up", "right", "right"])[1:])
    assert plan.chosen == "up"


def test_plan_is_drawn_and_only_when_given(room):
    world = initial_world(room)
    plan = overlays.plan_overlay(world, ("up", "up", "right"), {"up": 0.2, "right": 0.6,
                                                                "stop": 0.9})
    layout = render.layout_for(room.width, room.height, 30)
    drawn = render.render_world(world, cell=30, plan=plan, window=False)
    plain = render.render_world(world, cell=30, window=False)
    for cell in ((0, 1), (0, 2), (1, 2)):  # the predicted cells, numbered 1..3
        assert in_cell(drawn, layout, cell, overlays.PLAN_ROBOT) > 0
        assert in_cell(plain, layout, cell, overlays.PLAN_ROBOT) == 0
    # the chosen first command's bar (green) lies in the cell above the robot
    assert in_cell(drawn, layout, (0, 1), overlays.COST_CHOSEN) > 0
    assert in_cell(drawn, layout, (1, 0), overlays.COST_BAR) > 0  # right: the other bar
    assert not colour_mask(plain, overlays.COST_CHOSEN).any()


def test_predicted_collision_is_ringed(room):
    world = step(initial_world(room), "right")  # robot (1, 0); the crasher moves down to (2, 0)
    plan = overlays.plan_overlay(world, ("right",), {"right": 1.0})
    assert plan.worlds[0].collided
    layout = render.layout_for(room.width, room.height, 30)
    image = render.render_world(world, cell=30, plan=plan, window=False)
    assert in_cell(image, layout, (2, 0), overlays.PLAN_COLLISION) > 0


# ------------------------------------------------------------------------------ legend


def test_legend_draws_every_mark_once():
    image = render_legend(800)
    assert image.dtype == np.uint8 and image.shape[1] == 800
    for colour in (render.ROBOT, render.AGENT, render.OBSTACLE, render.WAYPOINT_ACTIVE,
                   render.WINDOW, render.ARROW, overlays.CROSS, overlays.PLAN_ROBOT,
                   overlays.COST_CHOSEN):
        assert colour_mask(image, colour).any(), colour
    assert len({e.text for e in ENTRIES}) == len(ENTRIES)
    assert render_legend(400).shape[0] > image.shape[0]  # one column when narrow


# ------------------------------------------------------------------------------ movies


def test_replay_has_one_frame_per_tick_and_encodes(room):
    short = tuple(rollout(initial_world(room), ["up", "up"]))
    long = tuple(rollout(initial_world(room), ["right"] * 5))
    tracks = [Track("A", short), Track("B", long)]
    frames = replay_frames(tracks)
    assert frame_count(tracks) == len(frames) == 6
    assert len({f.shape for f in frames}) == 1
    import imageio.v3 as iio

    gif = encode_movie(frames, ".gif", fps=10)
    assert gif[:6] in (b"GIF87a", b"GIF89a")
    assert iio.imread(io.BytesIO(gif), index=None, extension=".gif").shape[0] == 6
    mp4 = encode_movie(frames[:3], ".mp4", fps=10)
    assert mp4[4:8] == b"ftyp"


def test_movie_format_is_checked():
    from learch.core.errors import UserError

    with pytest.raises(UserError, match=".gif or .mp4"):
        encode_movie([np.zeros((4, 4, 3), np.uint8)], ".avi")




def test_collision_crosses_tell_avoidable_from_unavoidable():
    """The dead end of tests/test_evaluation.py: waiting, the robot is hit where nothing
    escapes it (grey cross); walking out to meet the intruder was avoidable (red)."""
    dead_end = parse_scenario(DEAD_END)
    start = initial_world(dead_end)
    waited = rollout(start, ["stop", "stop", "right", "right", "right", "right"])
    eager = rollout(start, ["right", "stop", "right", "right", "right"])
    assert overlays.collision_marks([start, *waited]) == {(0, 0): False}
    assert overlays.collision_marks([start, *eager]) == {(1, 0): True}
    layout = render.layout_for(dead_end.width, dead_end.height, cell=30)
    for path, colour in (([start, *waited], overlays.CROSS_UNAVOIDABLE),
                         ([start, *eager], overlays.CROSS)):
        image = render.render_world(path[-1], cell=30, path=path, window=False)
        cell = next(iter(overlays.collision_marks(path)))
        x0, y0, x1, y1 = layout.cell_box(cell)
        patch = image[y0:y1, x0:x1].reshape(-1, 3)
        assert (patch == colour).all(axis=1).any()
        red = (patch == overlays.CROSS).all(axis=1).any()
        assert red == (colour == overlays.CROSS)  # no red cross where nothing escaped it
    assert any(entry.text == "a collision no command escaped" for entry in ENTRIES)
