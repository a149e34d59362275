"""The space-time dynamic programme of the demonstrator, over only the states a plan needs.

docs/design.md §4. When no agent depends on the robot, the agents' cells at every tick are fixed, and
the state is ``(tick, waypoint index k, cell, last moving direction d)``. The value of a state
is the exact best ``collisions * COLLISION_COST + style cost`` of finishing from it, ``INF``
when no plan finishes in time; a plan is read off the values tick by tick
(:func:`learch.expert.tables.read_plan`).

A :class:`SpaceTimeTable` holds these values over a *domain* and a time window
``[root tick, end]``:

* ``end``: the values are those of plans finishing by ``end`` (the scenario's horizon, or
  less). Every tick costs at least 1, so a collision-free value ``v`` at tick ``t`` with
  ``t + v <= end`` is also the value with the full horizon: any plan as good finishes by
  ``t + v`` (:meth:`SpaceTimeTable.exact`).
* the domain: states reachable from the root state (``tick >= tmin[k][cell]``, the breadth-first
  earliest arrival, waypoints in order) that can still finish by ``end`` (``tick + ticks[k][cell]
  <= end``, :func:`learch.expert.tables.tick_bounds`). It holds every successor of its states
  that can finish, so the programme restricted to it is exact on it. Without a root the domain
  is every state (the whole table, as for small worlds).

Per tick and waypoint index the programme runs, vectorised with numpy, over the bounding box
of the domain's cells; states in a box but outside the domain get upper bounds, never read.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from learch.core.grid import UNREACHABLE, geodesic_distances
from learch.core.scenario import Scenario
from learch.core.tracks import _track
from learch.core.world import COMMANDS, DELTAS, DIRECTION_OF, Position, initial_world
from learch.core.world import _intended_move as intended_move
from learch.expert.costs import (
    COLLISION_COST,
    INF,
    NO_DIRECTION,
    STOP,
    StyleCosts,
    headings,
    move_cost,
    pair_penalty,
    stop_cost,
    tick_cost,
    tick_value,
    turn_extra,
)

_REVERSE = {"up": "down", "down": "up", "left": "right", "right": "left", "stop": "stop"}


def _never(field: str, message: str) -> Exception:  # pragma: no cover
    """The replay's error callback: a loaded scenario's scripts were checked already."""
    raise AssertionError(f"{field}: {message}")


class AgentTracks:
    """The agents' cells tick by tick (the robot never influences them here), extended on
    demand, and per tick what the programme and the read-out need of them."""

    def __init__(self, scenario: Scenario, costs: StyleCosts, free: set[Position]):
        self.scenario, self.costs, self.free = scenario, costs, free
        self._world = initial_world(scenario, scenario.starts[0])
        self.positions: list[tuple[Position, ...]] = [tuple(a.position for a in self._world.agents)]
        self.after_count: list[dict[Position, int]] = []
        self.swaps: list[dict[tuple[Position, Position], int]] = []
        self.headings: list[tuple[int | None, ...]] = []
        self._lining: dict[int, tuple[list, list]] = {}
        self._scripts: list[tuple] | None = None
        """Per agent, what moves it (:meth:`_agent_plan`), made on first use."""
        self._unblocked: dict[int, dict[Position, Position]] = {
            i: {} for i, a in enumerate(scenario.agents) if a.motion.kind == "ahead"}

    def extend(self, end: int) -> None:
        """Know the agents up to tick ``end`` (at most the horizon)."""
        while len(self.positions) <= end:
            before = self.positions[-1]
            after = self._next_positions(len(self.positions) - 1, before)
            self.positions.append(after)
            count: dict[Position, int] = {}
            swaps: dict[tuple[Position, Position], int] = {}
            for p, q in zip(before, after):
                count[q] = count.get(q, 0) + 1
                if p != q:
                    swaps[(p, q)] = swaps.get((p, q), 0) + 1
            self.after_count.append(count)
            self.swaps.append(swaps)
            # Headings only matter to ``lining`` (tick_cost reads them for its agent terms).
            self.headings.append(headings(self.scenario, before, after)
                                 if self.costs.agent_terms else ())

    def _next_positions(self, tick: int, before: tuple[Position, ...]) -> tuple[Position, ...]:
        """The agents' cells after tick ``tick``, as :func:`learch.core.world.step` moves them
        (the robot never matters here): a script's cells come from its replay
        (``learch.core.tracks._track``), an ``ahead`` agent's move from
        ``learch.core.world._intended_move`` against the cells taken so far this tick, in
        agent order (the same set operations as ``learch.core.world._move_agents``)."""
        if self._scripts is None:
            self._scripts = self._agent_plan()
        occupied = set(before)
        after = list(before)
        for i, cells, phase, period, unblocked in self._scripts:
            p = before[i]
            if cells is not None:  # a script: its replayed cell
                target = cells[tick + 1]
                if target != p:
                    occupied.discard(p)
                    after[i] = target
                occupied.add(target)  # discarding then adding the same cell is adding it
            elif (tick + phase) % period:
                occupied.add(p)  # an ``ahead`` agent between its moves
            else:
                # Its move with nothing in the way (cached by cell), stopped by a taken cell.
                target = unblocked.get(p)
                if target is None:
                    target = unblocked[p] = intended_move(self.scenario, i, tick, p, set(), None)[1]
                occupied.discard(p)
                if target in occupied:
                    target = p
                occupied.add(target)
                after[i] = target
        return tuple(after)

    def _agent_plan(self) -> list[tuple]:
        """Per agent, in order: ``(index, cells, phase, period, unblocked)``; ``cells`` the
        script's replayed cells tick by tick as tuples (``None`` for an ``ahead`` agent)."""
        plan = []
        for i, spec in enumerate(self.scenario.agents):
            if spec.motion.kind == "script":
                track = _track(self.scenario, i, _never)
                plan.append((i, list(zip(track[:, 0].tolist(), track[:, 1].tolist())), 0, 1, None))
            else:
                plan.append((i, None, spec.motion.phase, spec.motion.period, self._unblocked[i]))
        return plan

    def collisions(self, t: int, robot: Position, robot_after: Position) -> int:
        """Collisions of the robot going ``robot -> robot_after`` during tick ``t``."""
        count = self.after_count[t].get(robot_after, 0)
        if robot_after != robot:
            count += self.swaps[t].get((robot_after, robot), 0)
        return count

    def step_cost(self, t: int, last: int, move: int, robot: Position,
                  robot_after: Position) -> int:
        """Style cost of ``move`` during tick ``t`` (:func:`learch.expert.costs.tick_cost`)."""
        return tick_cost(self.costs, last, move, robot, robot_after, self.positions[t],
                         self.positions[t + 1], self.headings[t])

    def lining_entries(self, t: int) -> tuple[list, list]:
        """``lining`` terms of tick ``t``: ``(move, x, y, penalty)`` by the robot's cell before
        the move, and ``(x, y, d)`` where a stop waits behind an agent heading ``d``."""
        if t not in self._lining:
            self._lining[t] = self._lining_terms(t)
        return self._lining[t]

    def _lining_terms(self, t: int) -> tuple[list, list]:
        scenario, costs = self.scenario, self.costs
        penalties, queued = [], []
        before, after = self.positions[t], self.positions[t + 1]
        for p, q, heading in zip(before, after, self.headings[t]):
            if heading is None:
                continue
            dx, dy = DELTAS[COMMANDS[heading]]
            r = (q[0] - dx, q[1] - dy)
            if scenario.in_bounds(r):
                queued.append((r[0], r[1], heading))
            if COMMANDS[heading] not in scenario.commands:
                continue
            # The penalty needs the agent level with or just behind the robot after the move,
            # in a neighbouring lane (see pair_penalty): four candidate cells for the robot.
            for side in (-1, 1):
                for back in (0, 1):
                    robot_after = (q[0] + side * dy + back * dx, q[1] + side * dx + back * dy)
                    x, y = robot_after[0] - dx, robot_after[1] - dy
                    if (x, y) in self.free and robot_after in self.free:
                        value = pair_penalty(costs, heading, (x, y), robot_after, p, q)
                        if value:
                            penalties.append((heading, x, y, value))
        return penalties, queued


@dataclasses.dataclass
class _Tick:
    """The cost of each command during one tick, by the robot's cell before it, over the
    union ``region`` ``(y0, y1, x0, x1)`` of the tick's boxes (index ``[y - y0, x - x0]``)."""

    region: tuple[int, int, int, int]
    moves: dict[int, np.ndarray]
    """Per moving command: tick cost, collisions and ``lining`` penalties."""
    stop: np.ndarray
    """``stop``: tick and stop cost, and collisions."""
    queued: np.ndarray | None = None
    """``lining``: ``queued[d, y, x]``, a stop there waits behind an agent heading ``d``."""


class SpaceTimeTable:
    """Exact values over a domain and a time window (see the module docstring)."""

    def __init__(self, tables, root: tuple[int, int, Position] | None, end: int):
        scenario = tables.scenario
        self.tables, self.root, self.end = tables, root, end
        self.horizon, self.n = scenario.horizon, len(scenario.waypoints)
        self.depth = 5 if tables.costs.tracks_direction else 1
        self.start_tick, self.start_level = (root[0], root[1]) if root else (0, 0)
        self.tmin = _earliest(tables, root)
        self.boxes: list[list] = []
        self.layers: list[list] = []
        self.states = 0
        """States computed (the boxes' sizes times the directions)."""
        tables.agents.extend(end)
        _build(self)
        del self.tables  # the scenario's tables hold this table: no cycle keeps it alive

    def value(self, t: int, k: int, cell: Position, d: int) -> int:
        """The value of a state the domain holds, or of a successor of one."""
        if k >= self.n:
            return 0
        if t >= self.end or t < self.start_tick or k < self.start_level:
            return INF
        box = self.boxes[t - self.start_tick][k]
        x, y = cell
        if box is None or not (box[0] <= y < box[1] and box[2] <= x < box[3]):
            return INF
        layer = self.layers[t - self.start_tick][k]
        return int(layer[d if self.depth == 5 else 0, y - box[0], x - box[2]])

    def bound(self, t: int, k: int, cell: Position, d: int) -> int:
        """An upper bound on the state's value with the full horizon (``INF``: none known)."""
        if k < self.n and (t < self.start_tick or k < self.start_level
                           or self.tmin[k][cell[1], cell[0]] > t):
            return INF
        return self.value(t, k, cell, d)

    def exact(self, t: int, k: int, cell: Position, d: int) -> int | None:
        """The state's value with the scenario's full horizon, or ``None`` when this table
        cannot tell (the state is outside the domain, or a plan finishing after ``end``
        might be as good)."""
        if k >= self.n:
            return 0
        if t < self.start_tick or k < self.start_level or self.tmin[k][cell[1], cell[0]] > t:
            return None
        value = self.value(t, k, cell, d)
        if self.end >= self.horizon:
            return value
        if value < COLLISION_COST and t + value <= self.end:
            return value
        return None


def _earliest(tables, root: tuple[int, int, Position] | None) -> list[np.ndarray]:
    """``tmin[k]``: a lower bound on the tick the robot can stand on each cell with waypoint
    index ``k`` (0 everywhere without a root); ``INF`` where it cannot."""
    scenario = tables.scenario
    n = len(scenario.waypoints)
    shape = (scenario.height, scenario.width)
    if root is None:
        return [np.zeros(shape, np.int64) for _ in range(n)]
    tick, level, cell = root
    tmin = [np.full(shape, INF, np.int64) for _ in range(n)]
    arrival = tick
    source = cell
    for k in range(level, n):
        tmin[k] = np.where(tables.forward_from(source) == UNREACHABLE, INF,
                           arrival + tables.forward_from(source))
        target = scenario.waypoints[k]
        arrival = int(tmin[k][target[1], target[0]])
        if arrival >= INF:
            break
        source = target
    return tmin


def distances_to(scenario: Scenario, target: Position, commands) -> np.ndarray:
    """:func:`learch.core.grid.geodesic_distances`; on a map without obstacles where all four
    moves are allowed these are the Manhattan distances, computed directly."""
    if all(c in commands for c in _REVERSE) and not scenario.obstacles.any():
        ys, xs = np.indices(scenario.obstacles.shape)
        return (np.abs(xs - target[0]) + np.abs(ys - target[1])).astype(np.int64)
    return geodesic_distances(scenario, target, commands)


def forward_distances(scenario: Scenario, source: Position) -> np.ndarray:
    """Fewest moves from ``source`` to every cell with the scenario's commands."""
    return distances_to(scenario, source, [_REVERSE[c] for c in scenario.commands])


def _boxes(table: SpaceTimeTable) -> None:
    """Per tick and waypoint index, the bounding box ``(y0, y1, x0, x1)`` of the domain."""
    tables, first, end = table.tables, table.start_tick, table.end
    span = end - first
    table.boxes = [[None] * table.n for _ in range(span)]
    for k in range(table.start_level, table.n):
        # Each cell is in the domain from tick lo to tick hi; count the cells in the domain
        # per (row, tick) and per (column, tick) with difference arrays.
        lo = np.maximum(table.tmin[k], first) - first
        hi = np.minimum(end - tables.ticks_array[k], end - 1) - first
        ys, xs = np.nonzero(lo <= hi)
        if ys.size == 0:
            continue
        lo, hi = lo[ys, xs], hi[ys, xs]
        extent = []
        for index, size in ((ys, tables.scenario.height), (xs, tables.scenario.width)):
            counts = np.zeros((size, span + 1), np.int64)
            np.add.at(counts, (index, lo), 1)
            np.add.at(counts, (index, hi + 1), -1)
            active = np.cumsum(counts, axis=1)[:, :span] > 0
            extent.append((active.any(axis=0), np.argmax(active, axis=0),
                           size - np.argmax(active[::-1], axis=0)))
        (used, y0, y1), (_, x0, x1) = extent
        for i in np.flatnonzero(used):
            table.boxes[i][k] = (int(y0[i]), int(y1[i]), int(x0[i]), int(x1[i]))


def _tick_terms(tables, t: int, boxes: list) -> _Tick:
    """The costs of tick ``t`` over the union of ``boxes`` (see :class:`_Tick`)."""
    scenario, agents, costs = tables.scenario, tables.agents, tables.costs
    y0 = min(b[0] for b in boxes if b)
    y1 = max(b[1] for b in boxes if b)
    x0 = min(b[2] for b in boxes if b)
    x1 = max(b[3] for b in boxes if b)
    # Agents ending the tick on each cell, over the region grown by one cell.
    count = np.zeros((y1 - y0 + 2, x1 - x0 + 2), np.int64)
    for q in agents.positions[t + 1]:
        if y0 - 1 <= q[1] <= y1 and x0 - 1 <= q[0] <= x1:
            count[q[1] - y0 + 1, q[0] - x0 + 1] += 1
    inner = count[1:-1, 1:-1]
    terms = _Tick((y0, y1, x0, x1), {}, tick_value(inner, stop_cost(costs)))
    for ci, dx, dy in tables.moves:
        if ci != STOP:
            hit = count[1 + dy:y1 - y0 + 1 + dy, 1 + dx:x1 - x0 + 1 + dx]
            terms.moves[ci] = tick_value(hit, move_cost(costs, NO_DIRECTION, ci))  # turns: below
    for p, q in zip(agents.positions[t], agents.positions[t + 1]):
        # A robot leaving q for p while the agent goes p -> q swaps with it.
        command = DIRECTION_OF.get((p[0] - q[0], p[1] - q[1]))
        if command not in (None, "stop") and COMMANDS.index(command) in terms.moves:
            if y0 <= q[1] < y1 and x0 <= q[0] < x1:
                terms.moves[COMMANDS.index(command)][q[1] - y0, q[0] - x0] += COLLISION_COST
    if costs.agent_terms:
        penalties, queued = agents.lining_entries(t)
        for ci, x, y, value in penalties:
            if ci in terms.moves and y0 <= y < y1 and x0 <= x < x1:
                terms.moves[ci][y - y0, x - x0] += value
        terms.queued = np.zeros((5, y1 - y0, x1 - x0), bool)
        for x, y, d in queued:
            if y0 <= y < y1 and x0 <= x < x1:
                terms.queued[d, y - y0, x - x0] = True
    return terms


def _build(table: SpaceTimeTable) -> None:
    """The backward programme, tick by tick, waypoint index by waypoint index."""
    tables = table.tables
    _boxes(table)
    table.layers = [[None] * table.n for _ in table.boxes]
    blocked = tables.scenario.obstacles
    for t in reversed(range(table.start_tick, table.end)):
        boxes = table.boxes[t - table.start_tick]
        if all(box is None for box in boxes):
            continue
        terms = _tick_terms(tables, t, boxes)
        for k in reversed(range(table.start_level, table.n)):
            box = boxes[k]
            if box is not None:
                layer = _level_tick(table, t, k, box, terms)
                layer[:, blocked[box[0]:box[1], box[2]:box[3]]] = INF
                table.layers[t - table.start_tick][k] = layer
                table.states += layer.size


def _following(table: SpaceTimeTable, t: int, k: int, box: tuple) -> np.ndarray:
    """Values at tick ``t + 1`` over ``box`` grown by one cell (``[d, y, x]``), ``INF`` outside
    the domain's box; the cell of waypoint ``k`` holds the values with the next one active."""
    y0, y1, x0, x1 = box
    canvas = np.full((table.depth, y1 - y0 + 2, x1 - x0 + 2), INF, np.int64)
    if t + 1 < table.end:
        nbox = table.boxes[t + 1 - table.start_tick][k]
        if nbox is not None:
            ya, yb = max(nbox[0], y0 - 1), min(nbox[1], y1 + 1)
            xa, xb = max(nbox[2], x0 - 1), min(nbox[3], x1 + 1)
            if ya < yb and xa < xb:
                layer = table.layers[t + 1 - table.start_tick][k]
                canvas[:, ya - y0 + 1:yb - y0 + 1, xa - x0 + 1:xb - x0 + 1] = \
                    layer[:, ya - nbox[0]:yb - nbox[0], xa - nbox[2]:xb - nbox[2]]
    wx, wy = table.tables.scenario.waypoints[k]
    if y0 - 1 <= wy <= y1 and x0 - 1 <= wx <= x1:
        for d in range(table.depth):
            canvas[d, wy - y0 + 1, wx - x0 + 1] = table.value(
                t + 1, k + 1, (wx, wy), d if table.depth == 5 else NO_DIRECTION)
    return canvas


def _level_tick(table: SpaceTimeTable, t: int, k: int, box: tuple, terms: _Tick) -> np.ndarray:
    """Values ``[d, y, x]`` at tick ``t`` with waypoint index ``k`` over ``box``: the best
    command (a move's cost depends on ``d`` only through the turn it makes)."""
    costs = table.tables.costs
    y0, y1, x0, x1 = box
    height, width = y1 - y0, x1 - x0
    following = _following(table, t, k, box)
    ry, rx = y0 - terms.region[0], x0 - terms.region[2]
    here = (slice(ry, ry + height), slice(rx, rx + width))
    best = following[:, 1:1 + height, 1:1 + width] + terms.stop[here]
    if costs.agent_terms:  # a stop waiting behind an agent heading the robot's way
        best += stop_cost(costs, terms.queued[:, here[0], here[1]]) - stop_cost(costs)
    infinite = np.full((height, width), INF, np.int64)
    moved = {}  # per move: its cost plus the value after it
    for ci, dx, dy in table.tables.moves:
        if ci != STOP:
            nd = ci if table.depth == 5 and costs.tracks_direction else 0
            moved[ci] = following[nd, 1 + dy:1 + dy + height, 1 + dx:1 + dx + width] \
                + terms.moves[ci][here]
    up, left, right, down = (moved.get(COMMANDS.index(c), infinite)
                             for c in ("up", "left", "right", "down"))
    vertical, horizontal = np.minimum(up, down), np.minimum(left, right)
    if table.depth == 1:
        np.minimum(best[0], np.minimum(vertical, horizontal), out=best[0])
    else:
        np.minimum(best[NO_DIRECTION], np.minimum(vertical, horizontal), out=best[NO_DIRECTION])
        # After last moving d: the same way, the opposite way (4 - d) or across (either way:
        # both cost turn_extra's turn, so their minimum is taken once).
        for d, same, opposite, across, side in ((0, up, down, horizontal, 1),
                                                (4, down, up, horizontal, 1),
                                                (1, left, right, vertical, 0),
                                                (3, right, left, vertical, 0)):
            plane = best[d]
            np.minimum(plane, same, out=plane)
            np.minimum(plane, opposite + turn_extra(costs, d, 4 - d), out=plane)
            np.minimum(plane, across + turn_extra(costs, d, side), out=plane)
    np.minimum(best, INF, out=best)
    return best
