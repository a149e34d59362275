"""The world view: pixel colours at known cells (app/render.py)."""

import numpy as np
import pytest

from learch.render import image as render
from learch.core.scenario import parse_scenario
from learch.core.world import initial_world, step

SCENARIO = """
name: render-test
map: |
  ..........
  ..##......
  ..##......
  ..........
  ......#...
  ..........
robot: [0, 0]
waypoints: [[9, 5], [1, 5], [4, 0]]
agents:
  - {name: mover, start: [5, 2], motion: {type: script, moves: RRUS}}
  - {name: sitter, start: [8, 0], motion: {type: script, moves: ""}}
  - {name: crasher, start: [2, 0], motion: {type: script, moves: LSSS}}
"""


@pytest.fixture(scope="module")
def scenario():
    return parse_scenario(SCENARIO)


def pixel(image, layout, cell, where="centre"):
    x0, y0, x1, y1 = layout.cell_box(cell)
    if where == "centre":
        return tuple(image[(y0 + y1) // 2, (x0 + x1) // 2])
    return tuple(image[y0 + 3, x0 + 3])  # near the top-left corner, inside the cell


def test_shape_and_dtype(scenario):
    image = render.render_world(initial_world(scenario), cell=20)
    layout = render.layout_for(scenario.width, scenario.height, 20)
    assert image.dtype == np.uint8
    assert image.shape == (layout.image_height, layout.image_width, 3)


def test_cells_have_their_colours(scenario):
    world = initial_world(scenario)
    layout = render.layout_for(scenario.width, scenario.height, 20)
    image = render.render_world(world, cell=20, window=False)
    assert pixel(image, layout, (0, 0)) == render.ROBOT
    assert pixel(image, layout, (2, 4), "corner") == render.OBSTACLE  # y counts from the bottom
    assert pixel(image, layout, (6, 1), "corner") == render.OBSTACLE
    assert pixel(image, layout, (5, 5), "corner") == render.FREE
    assert pixel(image, layout, (9, 5), "corner") == render.WAYPOINT_ACTIVE
    assert pixel(image, layout, (1, 5), "corner") == render.WAYPOINT_FUTURE
    assert pixel(image, layout, (5, 2)) == render.AGENT
    # a staying agent is a square (its corner is coloured), a moving one a triangle (not)
    x0, y0, _, _ = layout.cell_box((8, 0))
    assert tuple(image[y0 + 5, x0 + 5]) == render.AGENT
    x0, y0, _, _ = layout.cell_box((5, 2))
    assert tuple(image[y0 + 3, x0 + 16]) != render.AGENT  # top-right, beside the tip


def agent_mask(image, layout, cell):
    x0, y0, x1, y1 = layout.cell_box(cell)
    return (image[y0:y1, x0:x1] == np.array(render.AGENT)).all(axis=2)


def test_triangle_points_to_next_move(scenario):
    world = initial_world(scenario)  # the mover's next move is right
    layout = render.layout_for(scenario.width, scenario.height, 20)
    mask = agent_mask(render.render_world(world, cell=20, window=False), layout, (5, 2))
    # pointing right: tall at its base (left), narrow at its tip (right)
    assert mask[:, 5].sum() > mask[:, 14].sum() > 0
    up_world = step(step(world, "up"), "up")  # the mover's third move is up
    assert up_world.agents[0].next_move == "up"
    image_up = render.render_world(up_world, cell=20, window=False)
    mask_up = agent_mask(image_up, layout, up_world.agents[0].position)
    # pointing up: wide at its base (bottom rows), narrow at its tip (top rows)
    assert mask_up[14].sum() > mask_up[5].sum() > 0


def test_reached_waypoint_turns_grey_and_next_is_active(scenario):
    world = initial_world(scenario)
    for command in ["up"] * 5 + ["right"] * 9:
        world = step(world, command)
    assert world.waypoint_index == 1
    layout = render.layout_for(scenario.width, scenario.height, 20)
    image = render.render_world(world, cell=20, window=False)
    assert pixel(image, layout, (1, 5), "corner") == render.WAYPOINT_ACTIVE
    assert pixel(image, layout, (4, 0), "corner") == render.WAYPOINT_FUTURE


def test_window_outline_and_goal_arrow(scenario):
    world = initial_world(scenario)
    layout = render.layout_for(scenario.width, scenario.height, 20)
    with_window = render.render_world(world, cell=20)
    without = render.render_world(world, cell=20, window=False)
    # the window's right edge is the right edge of column x = 2
    _, y0, x1, y1 = layout.cell_box((2, 1))
    assert tuple(with_window[(y0 + y1) // 2, x1 - 1]) == render.WINDOW
    assert tuple(without[(y0 + y1) // 2, x1 - 1]) != render.WINDOW
    # waypoint (9, 5) is outside the window: an arrow is drawn
    assert render.outside_window(world)
    assert (with_window == np.array(render.ARROW)).all(axis=2).any()


def test_no_arrow_when_waypoint_inside_window(scenario):
    world = initial_world(scenario)
    for command in ["up"] * 5 + ["right"] * 7:
        world = step(world, command)
    assert world.robot == (7, 5) and not render.outside_window(world)
    image = render.render_world(world, cell=20)
    assert not (image == np.array(render.ARROW)).all(axis=2).any()


def test_collision_flagged(scenario):
    world = step(initial_world(scenario), "right")  # the crasher moves left into the robot
    assert world.collided
    layout = render.layout_for(scenario.width, scenario.height, 20)
    image = render.render_world(world, cell=20, window=False)
    x0, y0, x1, _ = layout.cell_box(world.robot)
    assert tuple(image[y0, (x0 + x1) // 2]) == render.COLLISION  # a red ring round the cell
    header = image[: layout.header]
    assert (header == np.array(render.COLLISION)).all(axis=2).any()
    calm = render.render_world(initial_world(scenario), cell=20, window=False)
    assert not (calm[: layout.header] == np.array(render.COLLISION)).all(axis=2).any()


def test_tick_changes_the_header(scenario):
    world = initial_world(scenario)
    layout = render.layout_for(scenario.width, scenario.height, 20)
    a = render.render_world(world, cell=20)[: layout.header]
    b = render.render_world(step(world, "up"), cell=20)[: layout.header]
    assert not np.array_equal(a, b)


def test_same_world_same_pixels(scenario):
    world = step(initial_world(scenario), "up")
    assert np.array_equal(render.render_world(world), render.render_world(world))


def test_side_by_side():
    a = np.zeros((10, 4, 3), np.uint8)
    b = np.zeros((6, 5, 3), np.uint8)
    both = render.side_by_side([a, b], gap=3)
    assert both.shape == (10, 12, 3)
    assert (both[:, 4:7] == 255).all()
