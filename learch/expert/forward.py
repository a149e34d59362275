"""A* forward over space-time for robot-independent agents: the demonstrator's plans on big
worlds (docs/design.md §4).

When no agent depends on the robot (:func:`learch.core.world.agents_depend_on_robot` is
``False``) the agents' cells at every tick are known (:class:`learch.expert.spacetime.AgentTracks`),
and a plan is a path over states ``(tick, waypoint index, cell, last moving direction)``.
:func:`search_tracks` searches that graph forward from the world asked about, expanding only
the states a plan can still need, instead of the backward programme over every state of a
window (:mod:`learch.expert.spacetime`), which small worlds keep: there one table answers every
replanning question.

The value is the demonstrator's: ``collisions * COLLISION_COST + style cost``, ordered
lexicographically as ``(collisions, style cost)``; ties go to the plan whose first differing
command comes first in :data:`learch.core.world.COMMANDS`, which is the plan the space-time
table's read-out gives (:func:`learch.expert.tables.read_plan`): in space-time every path to a
state has the same length, so keying the heap on ``(collisions, cost + heuristic, commands)``
pops the optimal plan that is first in that order (the argument of :mod:`learch.expert.astar`).
The cost of one tick is :func:`learch.expert.costs.tick_cost`'s, read from the agents' tracks
(:meth:`AgentTracks.step_cost`).

The heuristic is consistent and admissible: the breadth-first ticks left
(:func:`learch.expert.tables.tick_bounds`), plus the fewest turn costs any path to the active
waypoint pays from the last direction (it must move once in every direction the waypoint lies
in: :func:`turn_bounds`), plus for each later waypoint the fewest turn costs its leg pays
whatever the direction it starts with.
"""

from __future__ import annotations

import heapq
import itertools

from learch.core.world import COMMANDS, World
from learch.expert.costs import INF, NO_DIRECTION, STOP, Plan, StyleCosts, tick_cost, turn_extra

_SIGNS = ((-1, 0), (1, 0), (0, -1), (0, 1))
"""Directions a waypoint can lie in, as ``(sign of dx, sign of dy)``: left, right, down, up."""
_DIRECTION = {(-1, 0): COMMANDS.index("left"), (1, 0): COMMANDS.index("right"),
              (0, -1): COMMANDS.index("down"), (0, 1): COMMANDS.index("up")}


def turn_bounds(costs: StyleCosts, moves: list[int]) -> list:
    """``bound[d][sx + 1][sy + 1][e]``: the fewest turn costs
    (:func:`~learch.expert.costs.turn_extra`) of a sequence of ``moves`` after last direction
    ``d`` that moves in every direction of ``(sx, sy)`` (the signs of a target's offset) and
    ends with ``e``; :data:`INF` when none does. Three moves suffice: dropping a move from a
    sequence never adds turn cost."""
    bound = [[[[INF] * 5 for _ in range(3)] for _ in range(3)] for _ in range(5)]
    sequences = [s for length in (1, 2, 3) for s in itertools.product(moves, repeat=length)]
    for d in range(5):
        for sx in (-1, 0, 1):
            for sy in (-1, 0, 1):
                needed = {_DIRECTION[s] for s in ((sx, 0), (0, sy)) if s != (0, 0)}
                cell = bound[d][sx + 1][sy + 1]
                for sequence in sequences:
                    if needed <= set(sequence):
                        cost = sum(turn_extra(costs, a, b)
                                   for a, b in zip((d,) + sequence, sequence))
                        cell[sequence[-1]] = min(cell[sequence[-1]], cost)
    return bound


def _sign(value: int) -> int:
    return (value > 0) - (value < 0)


class Heuristic:
    """The search's heuristic (see the module docstring), per scenario and style:
    ``ticks[k][y][x] + turns[k][d][sx + 1][sy + 1]`` with ``(sx, sy)`` the signs of the offset
    to waypoint ``k``."""

    def __init__(self, tables):
        scenario, costs = tables.scenario, tables.costs
        moves = [ci for ci, _, _ in tables.moves if ci != STOP]
        self.ticks, self.waypoints = tables.ticks, scenario.waypoints
        n = len(self.waypoints)
        zero = [[[0] * 3 for _ in range(3)] for _ in range(5)]
        self.turns = [zero] * (n + 1)
        if not costs.tracks_direction or not moves:
            return
        bound = turn_bounds(costs, moves)
        after = [0] * 5  # turn costs of the legs after waypoint k, by the direction entering it
        for k in reversed(range(n)):
            self.turns[k] = [[[min(bound[d][sx][sy][e] + after[e] for e in moves)
                               for sy in range(3)] for sx in range(3)] for d in range(5)]
            if k:
                (ax, ay), (bx, by) = self.waypoints[k - 1], self.waypoints[k]
                leg = self.turns[k]
                after = [leg[e][_sign(bx - ax) + 1][_sign(by - ay) + 1] for e in range(5)]

    def __call__(self, k: int, x: int, y: int, d: int) -> int:
        if k >= len(self.waypoints):
            return 0
        ticks = self.ticks[k][y][x]
        if ticks >= INF:
            return INF
        tx, ty = self.waypoints[k]
        return ticks + self.turns[k][d][(tx > x) - (tx < x) + 1][(ty > y) - (ty < y) + 1]


class TooManyStates(Exception):
    """The search expanded more states than its limit (then the space-time table answers)."""


def search_tracks(tables, world: World, last: int, limit: int | None = None,
                  known: "KnownPlans | None" = None) -> Plan | None:
    """The demonstrator's plan from ``world`` (see the module docstring), or ``None`` when none
    reaches every waypoint within the horizon. Raises :class:`TooManyStates` after expanding
    ``limit`` states: a search whose collision-free plans are all blocked, or that has no plan,
    expands every state it can still reach. ``known``: states whose best way on is known
    (:class:`KnownPlans`), never expanded.

    A state is ``(t, k, x, y, d)``; the heap holds ``(collisions, cost + heuristic, commands,
    cost, state)``. The loop is written for speed: the heuristic and, except for ``lining``,
    the cost of a tick come from tables (:attr:`Heuristic.turns`, :func:`_tick_costs`)."""
    scenario, costs, agents = tables.scenario, tables.costs, tables.agents
    waypoints, horizon = scenario.waypoints, scenario.horizon
    n, ticks = len(waypoints), tables.ticks
    heuristic, turns = tables.heuristic, tables.heuristic.turns
    tick_costs = None if costs.agent_terms else _tick_costs(costs)
    track = costs.tracks_direction
    positions, after_count, swaps = agents.positions, agents.after_count, agents.swaps
    t0, (x0, y0), k0 = world.tick, world.robot, world.waypoint_index
    h0 = heuristic(k0, x0, y0, last)
    if h0 >= INF or t0 + ticks[k0][y0][x0] > horizon:
        return None
    heap: list = [(0, h0, b"", 0, t0, k0, x0, y0, last)]
    push, pop = heapq.heappush, heapq.heappop
    neighbours = tables.neighbours  # per cell, its moves (_moves_from)
    rest_of, done = ({} if known is None else known.states).get, (horizon + 1, n, -1, -1, 0)
    best: dict[tuple, tuple] = {}
    closed: set[tuple] = set()
    expanded = 0
    while heap:
        c, _, path, g, t, k, x, y, d = pop(heap)
        node = (t, k, x, y, d)
        if node in closed:
            continue
        closed.add(node)
        expanded += 1
        if expanded == limit:
            raise TooManyStates(expanded)
        if k >= n:
            return Plan(tuple(COMMANDS[i] for i in path), c, g, expanded)
        if t >= horizon:
            continue
        on = rest_of(node)
        if on is not None:  # the best way on is known: the whole plan instead (KnownPlans)
            push(heap, (c + on[0], g + on[1], path + on[2], g + on[1]) + done)
            continue
        if len(positions) <= t + 1:
            agents.extend(t + 1)
        count, swap = after_count[t], swaps[t]
        (tx, ty), here = waypoints[k], (x, y)
        around = neighbours.get(here)
        if around is None:
            around = neighbours[here] = _moves_from(tables, x, y)
        for ci, nx, ny, cell in around:
            if nx == tx and ny == ty:
                nk = k + 1
                (ax, ay), rest = (waypoints[nk], ticks[nk][ny][nx]) if nk < n else ((0, 0), 0)
            else:
                nk, ax, ay, rest = k, tx, ty, ticks[k][ny][nx]
            if t + 1 + rest > horizon:
                continue
            nd = d if ci == STOP else (ci if track else NO_DIRECTION)
            child = (t + 1, nk, nx, ny, nd)
            if child in closed:
                continue
            h = 0 if nk >= n else rest + turns[nk][nd][(ax > nx) - (ax < nx) + 1][(ay > ny) - (ay < ny) + 1]
            if h >= INF:
                continue
            hits = count.get(cell, 0)
            if ci != STOP:
                hits += swap.get((cell, here), 0)
            ng = g + (tick_costs[d][ci] if tick_costs else agents.step_cost(t, d, ci, here, cell))
            key = (c + hits, ng + h, path + _BYTES[ci])
            old = best.get(child)
            if old is not None and old <= key:
                continue
            best[child] = key
            push(heap, (key[0], key[1], key[2], ng, t + 1, nk, nx, ny, nd))
    return None


def _moves_from(tables, x: int, y: int) -> tuple:
    """The robot's moves from ``(x, y)`` that stay on the map's free cells, as ``(command
    index, nx, ny, (nx, ny))`` in ``tables.moves`` order (:func:`search_tracks` keeps them per
    cell: every search of a scenario visits the same cells again)."""
    width, height, blocked = tables.scenario.width, tables.scenario.height, tables.blocked
    return tuple((ci, x + dx, y + dy, (x + dx, y + dy)) for ci, dx, dy in tables.moves
                 if 0 <= x + dx < width and 0 <= y + dy < height and not blocked[y + dy][x + dx])


class KnownPlans:
    """The exact rest of the way from states on optimal plans: ``states[(t, k, x, y, d)] =
    (collisions, cost, commands as bytes)`` to the last waypoint. At most :attr:`LIMIT` states
    (then it starts afresh).

    A suffix of the plan first in command order among the optimal ones is the first optimal
    plan from its own first state (the value is additive and ordered lexicographically),
    whichever world the plan was searched from. So :func:`search_tracks` does not expand a
    popped known state: it puts the whole plan through it on the heap with its exact value;
    every other plan through that state with this prefix comes after it in the heap's order, so
    the plan found is the same, and a replanning search after a deviation (noise) ends soon
    after it rejoins a known plan (at the same tick) instead of searching to the last
    waypoint."""

    LIMIT = 200_000

    def __init__(self):
        self.states: dict[tuple, tuple[int, int, bytes]] = {}

    def add(self, tables, world: World, last: int, plan: Plan) -> None:
        """Record the states of ``plan``, an optimal plan from ``world`` with last direction
        ``last``, replayed over the agents' tracks as :func:`search_tracks` steps; nothing is
        recorded unless the replay gives the plan's collisions and cost."""
        along = _replay(tables, world, last, plan.commands)
        if along is None or along[-1][1:3] != (plan.collisions, plan.cost):
            return
        if len(self.states) + len(along) > self.LIMIT:
            self.states = {}
        path = bytes(COMMANDS.index(c) for c in plan.commands)
        total_c, total_g = plan.collisions, plan.cost
        for i, (state, c, g) in enumerate(along):
            self.states.setdefault(state, (total_c - c, total_g - g, path[i:]))


def _replay(tables, world: World, last: int, commands) -> list | None:
    """``[(state, collisions so far, cost so far)]`` along ``commands`` from ``world``, with
    :func:`search_tracks`'s transitions; ``None`` if a command leaves the map or an obstacle."""
    scenario, costs, agents = tables.scenario, tables.costs, tables.agents
    waypoints, n = scenario.waypoints, len(scenario.waypoints)
    deltas = {ci: (dx, dy) for ci, dx, dy in tables.moves}
    tick_costs = None if costs.agent_terms else _tick_costs(costs)
    t, (x, y), k, d = world.tick, world.robot, world.waypoint_index, last
    c = g = 0
    along = [((t, k, x, y, d), 0, 0)]
    width, height, blocked, track = scenario.width, scenario.height, tables.blocked, costs.tracks_direction
    after_count, swaps = agents.after_count, agents.swaps
    for command in commands:
        ci = _INDEX[command]
        if ci not in deltas or k >= n:
            return None
        dx, dy = deltas[ci]
        nx, ny = x + dx, y + dy
        if not (0 <= nx < width and 0 <= ny < height) or blocked[ny][nx]:
            return None
        if len(after_count) <= t:
            agents.extend(t + 1)
        cell, here = (nx, ny), (x, y)
        c += after_count[t].get(cell, 0)
        if ci != STOP:
            c += swaps[t].get((cell, here), 0)
        g += tick_costs[d][ci] if tick_costs else agents.step_cost(t, d, ci, here, cell)
        tx, ty = waypoints[k]
        if nx == tx and ny == ty:
            k += 1
        d = d if ci == STOP else (ci if track else NO_DIRECTION)
        t, x, y = t + 1, nx, ny
        along.append(((t, k, x, y, d), c, g))
    return along if k >= n else None


_BYTES = [bytes((i,)) for i in range(len(COMMANDS))]
_INDEX = {command: i for i, command in enumerate(COMMANDS)}


def _tick_costs(costs: StyleCosts) -> list[list[int]]:
    """``cost[last][move]``: :func:`~learch.expert.costs.tick_cost` of a style without agent
    terms (it depends on the last direction and the command only)."""
    return [[tick_cost(costs, last, move, (0, 0), (0, 0), (), (), ()) for move in range(5)]
            for last in range(5)]
