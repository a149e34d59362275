"""Per-scenario tables of the demonstrator: the space-time values, their bounds, the read-out.

docs/design.md §4. When :func:`learch.core.world.agents_depend_on_robot` is ``False`` the agents' cells
at every tick are fixed by the scenario, and the state is ``(tick, robot cell, waypoint index,
last moving direction)``. A backward dynamic programme (:mod:`learch.expert.spacetime`) gives
the exact cost-to-go of such states; a plan is read off it in ``O(ticks)`` (:func:`read_plan`).
On a small world (at most :data:`FULL_TABLE_STATES` states) the programme runs once over every
state, which makes replanning free; on a bigger one it runs from the world a plan is asked for,
over the states that plan can reach within a window of ticks just long enough to be exact, and
again from a later world whenever a question falls outside (:meth:`ScenarioTables.table_for`).
Both give the same values, so the same plans.

For agents that yield to the robot, :mod:`learch.expert.astar` searches over worlds instead;
its heuristic is :func:`relaxed_cost_to_go` (the exact style cost-to-go without agents and
horizon, a Dijkstra over (cell, last direction) per waypoint) and :func:`tick_bounds` (a
breadth-first bound on the ticks left, :func:`learch.core.grid.geodesic_distances`) prunes
states that cannot finish in time.
"""

from __future__ import annotations

import functools
import heapq
import logging
from collections.abc import Iterator

import numpy as np

from learch.core.grid import UNREACHABLE
from learch.core.scenario import Scenario
from learch.core.world import COMMANDS, DELTAS, Position, World, agents_depend_on_robot
from learch.expert.costs import (
    COLLISION_COST,
    INF,
    NO_DIRECTION,
    STOP,
    Plan,
    StyleCosts,
    move_cost,
    split_value,
    tick_cost,
    tick_value,
)
from learch.expert.spacetime import (
    AgentTracks,
    SpaceTimeTable,
    distances_to,
    forward_distances,
)

logger = logging.getLogger(__name__)

FULL_TABLE_STATES = 5_000_000
"""Worlds with at most this many space-time states (ticks x waypoints x cells x directions)
get one table over every state."""

MIN_SLACK, MAX_SLACK = 8, 128
"""Bounds of the ticks a table's window spans beyond the estimated plan."""


class ScenarioTables:
    """Per-scenario, per-style tables: tick bounds, and either the space-time values
    (independent agents) or the relaxed cost-to-go that is A*'s heuristic."""

    def __init__(self, scenario: Scenario, costs: StyleCosts,
                 full_table_states: int | None = None):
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
        self.blocked = scenario.obstacles.tolist()
        """``blocked[y][x]``: a static obstacle (lists: the forward search's hot path)."""
        self.neighbours: dict = {}
        """(x, y) -> the robot's moves from it, filled by the forward search
        (:func:`learch.expert.forward._moves_from`)."""
        self.ticks_array = [np.array(level, np.int64) for level in self.ticks]
        self.independent = not agents_depend_on_robot(scenario)
        self.table: SpaceTimeTable | None = None
        """The current space-time values (independent agents only)."""
        self._forward: dict[Position, np.ndarray] = {}
        self._slack = MIN_SLACK
        if self.independent:
            self.agents = AgentTracks(scenario, costs, self.free)
            depth = 5 if costs.tracks_direction else 1
            size = scenario.horizon * len(scenario.waypoints) * len(self.free) * depth
            limit = FULL_TABLE_STATES if full_table_states is None else full_table_states
            self.full = size <= limit
            """One table over every state."""

    @functools.cached_property
    def value(self) -> list:
        """A*'s heuristic: the relaxed cost-to-go ``value[k][y][x][d]``."""
        return relaxed_cost_to_go(self.scenario, self.costs, self.free)

    @functools.cached_property
    def heuristic(self):
        """The forward search's heuristic (:class:`learch.expert.forward.Heuristic`)."""
        from learch.expert.forward import Heuristic

        return Heuristic(self)

    @functools.cached_property
    def known_plans(self):
        """States on the optimal plans found so far (:class:`learch.expert.forward.KnownPlans`)."""
        from learch.expert.forward import KnownPlans

        return KnownPlans()

    def forward_from(self, cell: Position) -> np.ndarray:
        """Fewest moves from ``cell`` to every cell (:func:`forward_distances`), cached."""
        if cell not in self._forward:
            if len(self._forward) >= 64:
                self._forward.pop(next(iter(self._forward)))
            self._forward[cell] = forward_distances(self.scenario, cell)
        return self._forward[cell]

    def table_for(self, t: int, k: int, cell: Position, d: int) -> SpaceTimeTable:
        """A table whose value of the state is exact (:meth:`SpaceTimeTable.exact`): the
        current one, or a new one from this state with a window of ticks grown until exact.

        The window first spans the fewest ticks to finish, one turn per waypoint left and a
        slack; every time a later question falls outside, the slack doubles (a noisy
        demonstration strays from its plans, so fewer, longer tables pay off)."""
        if self.table is not None and self.table.exact(t, k, cell, d) is not None:
            return self.table
        horizon = self.scenario.horizon
        if self.full:
            self.table = SpaceTimeTable(self, None, horizon)
            return self.table
        needed = int(self.ticks[k][cell[1]][cell[0]])
        turns = self.costs.turn * (len(self.scenario.waypoints) - k)
        end = min(horizon, t + needed + turns + self._slack) if needed < INF else horizon
        if self.table is not None:
            self._slack = min(2 * self._slack, MAX_SLACK)
            known = self.table.bound(t, k, cell, d)
            if known < COLLISION_COST:  # a plan that good exists, so this window is exact
                end = min(horizon, t + known + self._slack)
        while True:
            table = SpaceTimeTable(self, (t, k, cell), end)
            logger.debug("space-time table from tick %d to %d: %d states", t, end, table.states)
            if table.exact(t, k, cell, d) is not None:
                break
            value = table.value(t, k, cell, d)
            if value < COLLISION_COST:  # every plan as good finishes by t + value
                end = min(horizon, t + value + self._slack)
            else:
                end = min(horizon, t + 2 * (end - t))
        self.table = table
        return table

    def collisions(self, t: int, robot: Position, robot_after: Position) -> int:
        """Collisions of the robot going ``robot -> robot_after`` during tick ``t``."""
        return self.agents.collisions(t, robot, robot_after)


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
            distances = distances_to(scenario, target, scenario.commands)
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
                candidate = after + move_cost(costs, last, move)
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


def read_plan(tables: ScenarioTables, world: World, last: int) -> Plan | None:
    """Follow the space-time values from ``world``: at each tick the first command, in
    :data:`COMMANDS` order, whose value equals the table's."""
    steps = plan_steps(tables, world, last)
    if steps is None:
        return None
    total, commands = steps
    collisions, cost = split_value(total)
    return Plan(tuple(commands), collisions=collisions, cost=cost)


def plan_steps(tables: ScenarioTables, world: World, last: int) -> tuple[int, Iterator[str]] | None:
    """The value of the plan :func:`read_plan` reads from ``world``, and its commands read one
    tick at a time (a caller that replans early reads only what it executes)."""
    t, robot, k = world.tick, world.robot, world.waypoint_index
    table = tables.table_for(t, k, robot, last)
    total = table.value(t, k, robot, last)
    if total >= INF:
        return None
    return total, _read(tables, table, t, robot, k, last, total)


def _read(tables: ScenarioTables, table: SpaceTimeTable, t: int, robot: Position, k: int,
          d: int, expected: int) -> Iterator[str]:
    costs, agents = tables.costs, tables.agents
    waypoints, free, n = tables.scenario.waypoints, tables.free, len(tables.scenario.waypoints)
    track = costs.tracks_direction
    while k < n:
        best = None
        for ci, dx, dy in tables.moves:
            robot_after = (robot[0] + dx, robot[1] + dy)
            if robot_after not in free:
                continue
            nk = k + 1 if robot_after == waypoints[k] else k
            nd = d if ci == STOP else (ci if track else NO_DIRECTION)
            step_value = tick_value(agents.collisions(t, robot, robot_after), tick_cost(
                costs, d, ci, robot, robot_after, agents.positions[t], agents.positions[t + 1],
                agents.headings[t],
            ))
            rest = table.value(t + 1, nk, robot_after, nd)
            if best is None or step_value + rest < best[0]:
                best = (step_value + rest, rest, ci, robot_after, nk, nd)
        if best is None or best[0] != expected:
            raise RuntimeError(
                f"demonstrator: table and step costs disagree at tick {t} on "
                f"{tables.scenario.name!r}"
            )
        _, expected, ci, robot, k, d = best
        t += 1
        yield COMMANDS[ci]
