"""A* over whole worlds, for scenarios whose agents yield to the robot (docs/design.md §4).

The state is the full world key plus the last moving direction, expanded with
:func:`learch.core.world.step`. The heuristic is the exact style cost-to-go of the problem
without agents and horizon (:func:`learch.expert.tables.relaxed_cost_to_go`), admissible and
consistent; the breadth-first bound on the ticks left (:func:`learch.expert.tables.tick_bounds`)
prunes states that cannot finish in time. Equal (collisions, cost) go to the path first in
command order, so the search finds exactly the plan the space-time table would.
"""

from __future__ import annotations

import heapq

from learch.core.world import COMMANDS, World, step, valid_commands
from learch.expert.costs import INF, NO_DIRECTION, STOP, Plan, headings, tick_cost
from learch.expert.tables import ScenarioTables


def search_worlds(tables: ScenarioTables, world: World, last: int) -> Plan | None:
    """A* over (world key, last direction), expanding with :func:`learch.core.world.step`."""
    scenario, costs = tables.scenario, tables.costs
    n, horizon = len(scenario.waypoints), scenario.horizon
    value, ticks = tables.value, tables.ticks
    track = costs.tracks_direction
    x0, y0 = world.robot
    h0 = value[world.waypoint_index][y0][x0][last]
    if h0 >= INF or world.tick + ticks[world.waypoint_index][y0][x0] > horizon:
        return None
    counter = 0
    heap: list = [(0, h0, b"", counter, 0, world, last)]
    best: dict[tuple, tuple] = {(world.key(), last): (0, h0, b"")}
    closed: set[tuple] = set()
    expanded = 0
    while heap:
        c, _, path, _, g, current, d = heapq.heappop(heap)
        node = (current.key(), d)
        if node in closed:
            continue
        closed.add(node)
        expanded += 1
        if current.done:
            return Plan(tuple(COMMANDS[i] for i in path), c, g, expanded)
        if current.tick >= horizon:
            continue
        before = tuple(a.position for a in current.agents)
        for command in valid_commands(current):
            ci = COMMANDS.index(command)
            after = step(current, command)
            nx, ny = after.robot
            nk = after.waypoint_index
            if nk < n and after.tick + ticks[nk][ny][nx] > horizon:
                continue
            nd = d if ci == STOP else (ci if track else NO_DIRECTION)
            h = value[nk][ny][nx][nd]
            child = (after.key(), nd)
            if h >= INF or child in closed:
                continue
            positions = tuple(a.position for a in after.agents)
            cost = tick_cost(costs, d, ci, current.robot, after.robot, before, positions,
                             headings(scenario, before, positions))
            ng = g + cost
            # Ties between equal (collisions, cost) go to the path first in command order.
            key = (c + after.collisions - current.collisions, ng + h, path + bytes((ci,)))
            old = best.get(child)
            if old is not None and old <= key:
                continue
            best[child] = key
            counter += 1
            heapq.heappush(heap, (key[0], key[1], key[2], counter, ng, after, nd))
    return None
