"""An ASCII picture of a world, for the terminal (``learch-nav show``) and for logs.

Pure: a function of the :class:`~learch.core.world.World` snapshot only. The map is drawn top row
first (``y`` counts from the bottom, docs/design.md §1); see :data:`LEGEND` for the characters.
"""

from __future__ import annotations

from learch.core.world import World

AGENT_GLYPHS: dict[str, str] = {"up": "^", "left": "<", "right": ">", "down": "v", "stop": "o"}
"""An agent is drawn pointing to its displayed next move (paper Fig. 2a: triangle or square)."""
ROBOT = "R"
COLLISION = "X"
OBSTACLE = "#"
FREE = "."
_WAYPOINT_GLYPHS = "123456789abcdefghijklmnopqrstuvwxyz"

LEGEND = (
    "legend: # obstacle, . free, R robot, 1-9 waypoints in order (then a-z), "
    "agents ^ < > v by next move, o staying, X robot on an agent"
)


def waypoint_glyph(index: int) -> str:
    """The character of waypoint ``index`` (0-based): ``1`` .. ``9``, then ``a`` .. ``z``."""
    return _WAYPOINT_GLYPHS[index] if index < len(_WAYPOINT_GLYPHS) else "*"


def header(world: World) -> str:
    """One line: scenario name, size, tick of horizon, active waypoint, collisions so far."""
    scenario = world.scenario
    n = len(scenario.waypoints)
    if world.done:
        goal = f"all {n} waypoints reached"
    else:
        x, y = world.active_waypoint
        goal = f"waypoint {world.waypoint_index + 1}/{n} at ({x}, {y})"
    parts = [
        scenario.name,
        f"{scenario.width}x{scenario.height}",
        f"tick {world.tick}/{scenario.horizon}",
        goal,
        f"robot at ({world.robot[0]}, {world.robot[1]})",
        f"collisions {world.collisions}",
    ]
    if scenario.open_edges:
        parts.append("open edges: " + ", ".join(sorted(scenario.open_edges)))
    return " | ".join(parts)


def grid_rows(world: World) -> list[str]:
    """The map with robot, agents and the waypoints still to reach, top row first.

    On one cell the robot wins over agents, agents over waypoints; the robot on an agent's cell
    is ``X``. Reached waypoints are no longer drawn.
    """
    scenario = world.scenario
    cells = [
        [OBSTACLE if scenario.obstacles[y, x] else FREE for x in range(scenario.width)]
        for y in range(scenario.height)
    ]
    for index in range(len(scenario.waypoints) - 1, world.waypoint_index - 1, -1):
        x, y = scenario.waypoints[index]
        cells[y][x] = waypoint_glyph(index)  # earlier waypoints drawn last, so they win
    for agent in world.agents:
        x, y = agent.position
        if scenario.in_bounds(agent.position):
            cells[y][x] = AGENT_GLYPHS[agent.next_move]
    x, y = world.robot
    cells[y][x] = COLLISION if world.agent_at(world.robot) is not None else ROBOT
    return ["".join(row) for row in reversed(cells)]


def world_to_ascii(world: World, with_header: bool = True) -> str:
    """The world as text: an optional :func:`header` line, then one line per map row."""
    rows = grid_rows(world)
    if with_header:
        rows.insert(0, header(world))
    return "\n".join(rows)
