"""Per-scenario tables of the demonstrator: the space-time dynamic programme and its bounds.

DESIGN §4. When :func:`learch.core.world.agents_depend_on_robot` is ``False`` the agents' cells
at every tick are fixed by the scenario, and the state is ``(tick, robot cell, waypoint index,
last moving direction)``. A backward dynamic programme over all such states
(:func:`space_time_cost_to_go`, numpy, once per scenario and style) gives the exact
cost-to-go; any plan is then read off it in ``O(ticks)`` (:func:`read_plan`), which makes
replanning nearly free.

For agents that yield to the robot, :mod:`learch.expert.astar` searches over worlds instead;
its heuristic is :func:`relaxed_cost_to_go` (the exact style cost-to-go without agents and
horizon, a Dijkstra over (cell, last direction) per waypoint) and :func:`tick_bounds` (a
breadth-first bound on the ticks left, :func:`learch.core.grid.geodesic_distances`) prunes
states that cannot finish in time.
"""

from __future__ import annotations

import functools
import heapq

import numpy as np

from learch.core.grid import UNREACHABLE, geodesic_distances
from learch.core.scenario import Scenario
from learch.core.world import (
    COMMANDS,
    DELTAS,
    DIRECTION_OF,
    Position,
    World,
    agents_depend_on_robot,
    initial_world,
    step,
)
from learch.expert.costs import (
    COLLISION_COST,
    INF,
    NO_DIRECTION,
    STOP,
    Plan,
    StyleCosts,
    headings,
    pair_penalty,
    tick_cost,
    turn_extra,
)


class ScenarioTables:
    """Per-scenario, per-style tables: tick bounds, and either the space-time cost-to-go
    (independent agents) or the relaxed cost-to-go that is A*'s heuristic."""

    def __init__(self, scenario: Scenario, costs: StyleCosts):
        self.scenario = scenario
        self.costs = costs
        self.free = {
            (x, y)
            for y in range(scenario.height)
            for x in range(scenario.width)
            if not scenario.obstacles[y, x]
        }
        self.moves = [
            (ci, DELTAS[c][0], DELTAS[c][1]) for ci, c in enumerate(COMMANDS)
            if c in scenario.commands
        ]
        self.ticks = tick_bounds(scenario)
        """Lower bound on the ticks to finish, ``ticks[k][y][x]`` with waypoint index ``k``."""
        self.independent = not agents_depend_on_robot(scenario)
        if self.independent:
            self._agent_tables()
            self.table = space_time_cost_to_go(self)
            """``table[t, k, y, x, d]``: exact value (collisions * COLLISION_COST + style cost)
            of the best way to finish from that state, ``INF`` when none finishes in time."""

    @functools.cached_property
    def value(self) -> list:
        """A*'s heuristic: the relaxed cost-to-go ``value[k][y][x][d]``."""
        return relaxed_cost_to_go(self.scenario, self.costs, self.free)

    def _agent_tables(self) -> None:
        scenario = self.scenario
        world = initial_world(scenario, scenario.starts[0])
        positions = [tuple(a.position for a in world.agents)]
        for _ in range(scenario.horizon):
            # Agents do not depend on the robot here, so a robot that stays gives their motion
            # (it never finishes: a start is never the first waypoint).
            world = step(world, "stop")
            positions.append(tuple(a.position for a in world.agents))
        self.positions = positions
        self.after_count: list[dict[Position, int]] = []
        self.swaps: list[dict[tuple[Position, Position], int]] = []
        self.headings: list[tuple[int | None, ...]] = []
        for t in range(scenario.horizon):
            before, after = positions[t], positions[t + 1]
            count: dict[Position, int] = {}
            swaps: dict[tuple[Position, Position], int] = {}
            for p, q in zip(before, after):
                count[q] = count.get(q, 0) + 1
                if p != q:
                    swaps[(p, q)] = swaps.get((p, q), 0) + 1
            self.after_count.append(count)
            self.swaps.append(swaps)
            self.headings.append(headings(scenario, before, after))

    def collisions(self, t: int, robot: Position, robot_after: Position) -> int:
        """Collisions of the robot going ``robot -> robot_after`` during tick ``t``."""
        count = self.after_count[t].get(robot_after, 0)
        if robot_after != robot:
            count += self.swaps[t].get((robot_after, robot), 0)
        return count


def tick_bounds(scenario: Scenario) -> list:
    """``ticks[k][y][x]``: fewest ticks to reach waypoints ``k..`` in order from ``(x, y)`` with
    the scenario's commands, ignoring agents and the horizon; :data:`INF` when impossible.

    Equal to the relaxed cost-to-go of the ``direct`` style with no last direction: per
    waypoint a breadth-first search, plus the ticks from that waypoint on. A robot standing on
    its active waypoint (a state no world reaches: the waypoint counts as reached) is valued as
    the relaxed search values it, one move out and back.
    """
    height, width = scenario.height, scenario.width
    levels = [np.zeros((height, width), np.int64)]
    for target in reversed(scenario.waypoints):
        rest = int(levels[0][target[1], target[0]])
        level = np.full((height, width), INF, np.int64)
        if rest < INF:
            distances = geodesic_distances(scenario, target, scenario.commands)
            reachable = distances != UNREACHABLE
            level[reachable] = distances[reachable] + rest
            level[target[1], target[0]] = _out_and_back(scenario, level, target)
        levels.insert(0, level)
    return [level.tolist() for level in levels]


def _out_and_back(scenario: Scenario, level: np.ndarray, target: Position) -> int:
    """``1 +`` the cheapest value of a cell one command away from ``target``."""
    best = INF
    for command in scenario.commands:
        dx, dy = DELTAS[command]
        cell = (target[0] + dx, target[1] + dy)
        if command != "stop" and scenario.is_free(cell):
            best = min(best, int(level[cell[1], cell[0]]))
    return INF if best >= INF else best + 1


def relaxed_cost_to_go(scenario: Scenario, costs: StyleCosts, free: set[Position]) -> list:
    """``value[k][y][x][d]``: cheapest style cost to reach waypoints ``k..`` in order from
    cell ``(x, y)`` with last moving direction ``d``, ignoring agents and the horizon."""
    waypoints = scenario.waypoints
    width, height = scenario.width, scenario.height
    moving = [ci for ci, c in enumerate(COMMANDS) if c in scenario.commands and ci != STOP]
    lasts = [NO_DIRECTION] + moving
    value: list = [None] * (len(waypoints) + 1)
    value[-1] = [[[0] * 5 for _ in range(width)] for _ in range(height)]
    for k in reversed(range(len(waypoints))):
        level = [[[INF] * 5 for _ in range(width)] for _ in range(height)]
        heap: list[tuple[int, int, int, int]] = []

        def relax(cell: Position, move: int, after: int) -> None:
            dx, dy = DELTAS[COMMANDS[move]]
            px, py = cell[0] - dx, cell[1] - dy
            if (px, py) not in free:
                return
            for last in lasts:
                candidate = after + costs.tick + turn_extra(costs, last, move)
                if candidate < level[py][px][last]:
                    level[py][px][last] = candidate
                    if last != NO_DIRECTION:
                        heapq.heappush(heap, (candidate, px, py, last))

        target = waypoints[k]
        following = value[k + 1][target[1]][target[0]]
        for move in moving:
            if following[move] < INF:
                relax(target, move, following[move])
        while heap:
            val, x, y, last = heapq.heappop(heap)
            if val > level[y][x][last] or (x, y) == target:
                continue  # stale, or entering the target advances to the next waypoint
            relax((x, y), last, val)
        value[k] = level
    return value


def _shifted(grid: np.ndarray, dx: int, dy: int, fill, yaxis: int) -> np.ndarray:
    """``out[..., y, x, ...] = grid[..., y + dy, x + dx, ...]``, ``fill`` off the map."""
    out = np.full_like(grid, fill)
    height, width = grid.shape[yaxis], grid.shape[yaxis + 1]
    dst = [slice(None)] * grid.ndim
    src = [slice(None)] * grid.ndim
    dst[yaxis] = slice(max(-dy, 0), height - max(dy, 0))
    src[yaxis] = slice(max(dy, 0), height - max(-dy, 0))
    dst[yaxis + 1] = slice(max(-dx, 0), width - max(dx, 0))
    src[yaxis + 1] = slice(max(dx, 0), width - max(-dx, 0))
    out[tuple(dst)] = grid[tuple(src)]
    return out


def _lining_arrays(tables: ScenarioTables, t: int) -> tuple[dict[int, np.ndarray], np.ndarray]:
    """Per-cell ``lining`` terms of tick ``t``: move penalties ``[move][y, x]`` by the robot's
    cell before the move, and ``queued[y, x, d]`` (waiting behind an agent heading ``d``)."""
    scenario, costs = tables.scenario, tables.costs
    height, width = scenario.height, scenario.width
    penalty = {ci: np.zeros((height, width), np.int64) for ci, _, _ in tables.moves}
    queued = np.zeros((height, width, 5), bool)
    before, after = tables.positions[t], tables.positions[t + 1]
    for p, q, heading in zip(before, after, tables.headings[t]):
        if heading is None:
            continue
        dx, dy = DELTAS[COMMANDS[heading]]
        r = (q[0] - dx, q[1] - dy)
        if scenario.in_bounds(r):
            queued[r[1], r[0], heading] = True
        if heading not in penalty:
            continue
        # The penalty needs the agent level with or just behind the robot after the move, in a
        # neighbouring lane (see pair_penalty): four candidate cells for the robot.
        for side in (-1, 1):
            for back in (0, 1):
                robot_after = (q[0] + side * dy + back * dx, q[1] + side * dx + back * dy)
                x, y = robot_after[0] - dx, robot_after[1] - dy
                if (x, y) in tables.free and robot_after in tables.free:
                    penalty[heading][y, x] += pair_penalty(
                        costs, heading, (x, y), robot_after, p, q
                    )
    return penalty, queued


def _tick_collisions(tables: ScenarioTables, t: int) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """Agents ending tick ``t`` on each cell (``count[y, x]``), and per move the agents that
    swap with a robot arriving at ``[y, x]`` by that move (``swap[move][y, x]``)."""
    scenario = tables.scenario
    count = np.zeros((scenario.height, scenario.width), np.int64)
    for q in tables.positions[t + 1]:
        count[q[1], q[0]] += 1
    swap = {ci: np.zeros((scenario.height, scenario.width), np.int64) for ci, _, _ in tables.moves}
    for p, q in zip(tables.positions[t], tables.positions[t + 1]):
        command = DIRECTION_OF.get((p[0] - q[0], p[1] - q[1]))
        if command not in (None, "stop") and COMMANDS.index(command) in swap:
            swap[COMMANDS.index(command)][q[1], q[0]] += 1
    return count, swap


def space_time_cost_to_go(tables: ScenarioTables) -> np.ndarray:
    """Backward dynamic programme over ``(tick, waypoint index, y, x, last direction)``."""
    scenario, costs = tables.scenario, tables.costs
    horizon, waypoints = scenario.horizon, scenario.waypoints
    n, height, width = len(waypoints), scenario.height, scenario.width
    free = ~scenario.obstacles
    table = np.empty((horizon + 1, n + 1, height, width, 5), np.int64)
    table[horizon] = INF
    table[horizon, n] = 0
    targets = {ci: _shifted(free, dx, dy, False, 0) for ci, dx, dy in tables.moves}
    turns = {
        ci: np.array([turn_extra(costs, last, ci) for last in range(5)], np.int64)
        for ci, _, _ in tables.moves
    }
    track = costs.tracks_direction
    for t in reversed(range(horizon)):
        following = table[t + 1]
        best = np.full((n + 1, height, width, 5), INF, np.int64)
        count, swap = _tick_collisions(tables, t)
        if costs.agent_terms:
            penalty, queued = _lining_arrays(tables, t)
        for ci, dx, dy in tables.moves:
            after = _shifted(following, dx, dy, INF, 1)
            after[:, ~targets[ci], :] = INF
            for k, (wx, wy) in enumerate(waypoints):
                if scenario.in_bounds((wx - dx, wy - dy)):
                    after[k, wy - dy, wx - dx, :] = following[k + 1, wy, wx, :]
            collisions = _shifted(count, dx, dy, 0, 0) + swap[ci] * (ci != STOP)
            if ci == STOP:
                extra = np.broadcast_to(
                    (costs.tick + costs.stop + COLLISION_COST * collisions)[:, :, None],
                    (height, width, 5),
                )
                if costs.agent_terms:
                    extra = extra - costs.stop * queued
                candidate = after + extra[None]
            else:
                extra = costs.tick + COLLISION_COST * collisions
                if costs.agent_terms:
                    extra = extra + penalty[ci]
                nd = ci if track else NO_DIRECTION
                candidate = (after[..., nd] + extra[None])[..., None] + turns[ci]
            np.minimum(best, candidate, out=best)
        np.minimum(best, INF, out=best)
        best[n] = 0
        table[t] = best
    return table


def read_plan(tables: ScenarioTables, world: World, last: int) -> Plan | None:
    """Follow the space-time table from ``world``: at each tick the first command, in
    :data:`COMMANDS` order, whose value equals the table's."""
    table, costs = tables.table, tables.costs
    waypoints, free, n = tables.scenario.waypoints, tables.free, len(tables.scenario.waypoints)
    t, robot, k, d = world.tick, world.robot, world.waypoint_index, last
    total = int(table[t, k, robot[1], robot[0], d])
    if total >= INF:
        return None
    commands = []
    track = costs.tracks_direction
    expected = total
    while k < n:
        best = None
        for ci, dx, dy in tables.moves:
            robot_after = (robot[0] + dx, robot[1] + dy)
            if robot_after not in free:
                continue
            nk = k + 1 if robot_after == waypoints[k] else k
            nd = d if ci == STOP else (ci if track else NO_DIRECTION)
            step_value = COLLISION_COST * tables.collisions(t, robot, robot_after) + tick_cost(
                costs, d, ci, robot, robot_after, tables.positions[t], tables.positions[t + 1],
                tables.headings[t],
            )
            rest = int(table[t + 1, nk, robot_after[1], robot_after[0], nd])
            if best is None or step_value + rest < best[0]:
                best = (step_value + rest, rest, ci, robot_after, nk, nd)
        if best is None or best[0] != expected:
            raise RuntimeError(
                f"demonstrator: table and step costs disagree at tick {t} on "
                f"{tables.scenario.name!r}"
            )
        _, expected, ci, robot, k, d = best
        commands.append(COMMANDS[ci])
        t += 1
    return Plan(tuple(commands), collisions=total // COLLISION_COST, cost=total % COLLISION_COST)
