"""Searches over safe intervals: the value of the demonstrator's collision-free plans, and the
plan itself, on worlds whose agents do not depend on the robot (docs/design.md §4).

Safe-interval path planning (Phillips and Likhachev 2011) keeps, per cell, the maximal runs of
ticks no agent occupies it (its *safe intervals*) instead of every tick. With the demonstrator's
styles waiting costs more than moving (``smooth``: tick + stop = 2 per tick) and a move's cost
depends on the last moving direction, so the earliest arrival in an interval does not dominate
the later ones. A state is ``(cell, safe interval, last direction, waypoint index)`` and holds
Pareto labels ``(tick, cost)``: ``(t1, c1)`` dominates ``(t2, c2)`` iff ``t1 <= t2`` and
``c1 + wait * (t2 - t1) <= c2`` (waiting in place keeps the last direction, ``wait`` the cost of
one stop, the same after every direction in ``smooth`` and ``direct``).

:func:`interval_value` is exact for collision-free plans: the least style cost of a plan that
reaches every waypoint in order within the horizon without a collision, or ``None`` when no
such plan exists (then the optimal plan collides, and only the forward search,
:func:`learch.expert.forward.search_tracks`, knows it). It handles the styles without agent
terms (``smooth``, ``direct``); ``lining`` raises :class:`NotHandled`.

Moves follow :func:`learch.expert.forward.search_tracks` exactly: a move during tick ``s``
from a cell into ``(nx, ny)`` collides with the agents in ``(nx, ny)`` after the tick and with
those swapping ``(nx, ny) -> cell``; a swap ends in the robot's cell, so it can only happen on
the last tick of the robot's interval there. A stop that an agent runs into is a collision, so
waiting stays inside the interval. The heuristic is the forward search's
(:class:`learch.expert.forward.Heuristic`): it does not depend on the tick, and a wait only adds
cost, so it stays consistent. Labels are popped deepest first among equal ``cost +
heuristic`` (on open worlds many plans tie; popping the cheapest first made the first search on
the S=100 world with 50 agents seven times slower).

:func:`search_intervals` is the plan: the forward search's loop over states keyed by
``(waypoint index, cell, last direction, safe interval)`` instead of the tick, labels kept only
when no waiting label of the same state is as good and first in command order, so its
collision-free plan is the forward search's, ties included (``None`` when there is no
collision-free plan: then the forward search, which knows the collisions, answers). The
demonstrator uses it with ``Demonstrator(search="intervals")`` (``learch-nav demo --search
intervals``), not by default: on the demonstrator's own questions (benchmarks/sipp_compare.py)
it expands as many states as the forward search (on open worlds a state is seldom reached
again at a later tick with a value worth keeping) at more work per state, and is slower.
"""

from __future__ import annotations

import heapq
import weakref
from bisect import bisect_right

from learch.core.world import COMMANDS, World
from learch.expert.costs import INF, NO_DIRECTION, STOP, Plan
from learch.expert.forward import _moves_from, _tick_costs


class NotHandled(Exception):
    """The interval search does not handle this style (agent terms, or a wait whose cost
    depends on the last direction)."""


class Occupancy:
    """``cells[cell]``: the sorted ticks ``t >= 1`` at which an agent is in ``cell`` (after
    tick ``t - 1``), known up to tick :attr:`upto` and extended on demand (:meth:`ensure`)."""

    def __init__(self, tables):
        self.agents, self.horizon = tables.agents, tables.scenario.horizon
        self.cells: dict = {}
        self.upto = 0

    def ensure(self, end: int) -> None:
        end = min(end, self.horizon)
        if end <= self.upto:
            return
        self.agents.extend(end)
        cells, after_count = self.cells, self.agents.after_count
        for t in range(self.upto, end):
            for cell in after_count[t]:
                found = cells.get(cell)
                if found is None:
                    cells[cell] = [t + 1]
                else:
                    found.append(t + 1)
        self.upto = end


_OCCUPANCY: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def occupancy(tables) -> Occupancy:
    """The agents' occupancy of ``tables``'s scenario, cached per
    :class:`~learch.expert.tables.ScenarioTables`."""
    found = _OCCUPANCY.get(tables)
    if found is None:
        found = _OCCUPANCY[tables] = Occupancy(tables)
    return found


def interval_value(tables, world: World, last: int) -> int | None:
    """The least style cost of a collision-free plan from ``world`` with last direction
    ``last`` (see the module docstring), or ``None`` when there is none.

    The agents are known up to a tick ``T`` (:class:`Occupancy`; at first twice the fewest
    ticks left, plus 32) and the search keeps to ticks up to ``T``; every plan that goes past
    ``T`` costs at least ``(T + 1 - tick) * least tick cost``, so an answer no greater than that
    is the optimum; otherwise ``T`` doubles, up to the horizon."""
    scenario, costs = tables.scenario, tables.costs
    if costs.agent_terms:
        raise NotHandled("agent terms")
    tick_costs = _tick_costs(costs)
    wait = tick_costs[0][STOP]
    if any(row[STOP] != wait for row in tick_costs):
        raise NotHandled("wait cost depends on the last direction")
    t0, (x0, y0), k0 = world.tick, world.robot, world.waypoint_index
    waypoints, horizon = scenario.waypoints, scenario.horizon
    if k0 >= len(waypoints):
        return 0
    h0 = tables.heuristic(k0, x0, y0, last)
    if h0 >= INF or t0 + tables.ticks[k0][y0][x0] > horizon:
        return None
    least = min(min(row) for row in tick_costs)
    occupied = occupancy(tables)
    span = 2 * tables.ticks[k0][y0][x0] + 32
    while True:
        occupied.ensure(t0 + span)
        cap = occupied.upto
        value = _search(tables, world, last, tick_costs, wait, h0, cap)
        if cap >= horizon or (value is not None and value <= (cap + 1 - t0) * least):
            return value
        span *= 2


def _search(tables, world: World, last: int, tick_costs, wait: int, h0: int,
            cap: int) -> int | None:
    """:func:`interval_value` over ticks up to ``cap`` (the agents known that far)."""
    scenario, costs, agents = tables.scenario, tables.costs, tables.agents
    can_wait = any(ci == STOP for ci, _, _ in tables.moves)
    dominance = wait if can_wait else INF  # without ``stop`` only the same tick dominates
    waypoints, horizon = scenario.waypoints, scenario.horizon
    n, ticks, heuristic = len(waypoints), tables.ticks, tables.heuristic
    track = costs.tracks_direction
    t0, (x0, y0), k0 = world.tick, world.robot, world.waypoint_index
    occupied = occupancy(tables).cells
    swaps = agents.swaps
    neighbours = tables.neighbours
    empty: list = []
    start_cell = (x0, y0)
    i0 = bisect_right(occupied.get(start_cell, empty), t0)
    labels: dict[tuple, list] = {(start_cell, i0, last, k0): [(t0, 0)]}
    heap = [(h0, 0, t0, x0, y0, i0, last, k0)]  # (f, -g, ...): deepest first among equal f
    push, pop = heapq.heappush, heapq.heappop
    while heap:
        f, g, t, x, y, i, d, k = pop(heap)
        g = -g
        if k >= n:
            return g
        here = (x, y)
        busy = occupied.get(here, empty)
        end = busy[i] - 1 if i < len(busy) else cap  # the last tick of this interval
        if end >= cap:
            end = cap - 1  # no move starts at the cap
        if t > end:
            continue
        tx, ty = waypoints[k]
        around = neighbours.get(here)
        if around is None:
            around = neighbours[here] = _moves_from(tables, x, y)
        row = tick_costs[d]
        for ci, nx, ny, cell in around:  # as forward.py's: a hot loop, inlined in both
            if ci == STOP:
                continue
            if nx == tx and ny == ty:
                nk = k + 1
                rest = ticks[nk][ny][nx] if nk < n else 0
            else:
                nk, rest = k, ticks[k][ny][nx]
            lo = t + 1
            last_arrival = min(end + 1 if can_wait else lo, horizon - rest)
            if lo > last_arrival:
                continue
            nd = ci if track else NO_DIRECTION
            h = 0 if nk >= n else heuristic(nk, nx, ny, nd)
            if h >= INF:
                continue
            move = row[ci]
            there = occupied.get(cell, empty)
            j = bisect_right(there, lo)
            count = len(there)
            swap_blocks = end + 1 <= last_arrival and swaps[end].get((cell, here), 0) > 0
            while j <= count:
                start_j = there[j - 1] + 1 if j else 0
                if start_j > last_arrival:
                    break
                end_j = there[j] - 1 if j < count else cap
                tau = lo if lo > start_j else start_j
                if tau <= end_j and not (swap_blocks and tau == end + 1):
                    ng = g + (tau - 1 - t) * wait + move
                    key = (cell, j, nd, nk)
                    stored = labels.get(key)
                    if stored is None:
                        labels[key] = [(tau, ng)]
                        push(heap, (ng + h, -ng, tau, nx, ny, j, nd, nk))
                    elif not any(ot <= tau and oc + dominance * (tau - ot) <= ng
                                     for ot, oc in stored):
                        stored[:] = [(ot, oc) for ot, oc in stored
                                     if not (tau <= ot and ng + dominance * (ot - tau) <= oc)]
                        stored.append((tau, ng))
                        push(heap, (ng + h, -ng, tau, nx, ny, j, nd, nk))
                j += 1
    return None


# The forward search's loop, with a state keyed ``(waypoint index, cell, last direction, safe
# interval)`` instead of ``(tick, ...)``: a label ``(t1, g1, p1)`` (tick, cost, commands) makes
# ``(t2, g2, p2)`` redundant when ``t1 <= t2`` and, waiting ``t2 - t1`` ticks,
# ``(g1 + wait * (t2 - t1), p1 + stops) <= (g2, p2)``: that wait is a plan of the search (the
# cell stays free within its interval), as good and first in command order, and every way on
# from ``p2`` is one from it (:func:`_admit`). Children that collide are dropped; the heap is
# keyed ``(cost + heuristic, commands)`` as the forward search's (its argument holds: every
# prefix of the plan first in command order among the optimal ones pops before any other goal).
# ``known`` (:class:`learch.expert.forward.KnownPlans`) is used as the forward search uses it,
# for rests without collisions.
def search_intervals(tables, world: World, last: int, limit: int | None = None,
                     known=None) -> Plan | None:
    """The demonstrator's collision-free plan from ``world`` (that of
    :func:`learch.expert.forward.search_tracks`, ties included), or ``None`` when there is no
    collision-free plan, when the style has agent terms, or past ``limit`` expansions (then the
    forward search answers). How it works: the comment above."""
    scenario, costs, agents = tables.scenario, tables.costs, tables.agents
    if costs.agent_terms:
        return None
    tick_costs = _tick_costs(costs)
    wait = tick_costs[0][STOP]
    if any(row[STOP] != wait for row in tick_costs):
        return None
    waypoints, horizon = scenario.waypoints, scenario.horizon
    n, ticks = len(waypoints), tables.ticks
    heuristic, turns = tables.heuristic, tables.heuristic.turns
    track = costs.tracks_direction
    t0, (x0, y0), k0 = world.tick, world.robot, world.waypoint_index
    h0 = heuristic(k0, x0, y0, last)
    if h0 >= INF or t0 + ticks[k0][y0][x0] > horizon:
        return None
    can_wait = any(ci == STOP for ci, _, _ in tables.moves)
    occupancy_ = occupancy(tables)
    occupancy_.ensure(t0 + 1)
    occupied = occupancy_.cells
    empty: list = []
    positions, after_count, swaps = agents.positions, agents.after_count, agents.swaps
    neighbours = tables.neighbours
    rest_of = ({} if known is None else known.states).get
    heap: list = [(h0, b"", 0, t0, k0, x0, y0, last)]
    push, pop = heapq.heappush, heapq.heappop
    start_key = (k0, x0, y0, last, bisect_right(occupied.get((x0, y0), empty), t0))
    labels: dict[tuple, list] = {start_key: [(t0, 0, b"")]}
    expanded = 0
    while heap:
        f, path, g, t, k, x, y, d = pop(heap)
        if k >= n:
            return Plan(tuple(COMMANDS[i] for i in path), 0, g, expanded)
        expanded += 1
        if expanded == limit:
            return None
        if t >= horizon:
            continue
        on = rest_of((t, k, x, y, d))
        if on is not None and on[0] == 0:
            push(heap, (g + on[1], path + on[2], g + on[1], horizon + 1, n, -1, -1, 0))
            continue
        if t + 1 > occupancy_.upto:  # the agents as far as the forward search knows them
            occupancy_.ensure(max(t + 1, len(positions) - 1))
        if len(positions) <= t + 1:
            agents.extend(t + 1)
        count, swap = after_count[t], swaps[t]
        (tx, ty), here = waypoints[k], (x, y)
        around = neighbours.get(here)
        if around is None:
            around = neighbours[here] = _moves_from(tables, x, y)
        row = tick_costs[d]
        for ci, nx, ny, cell in around:  # as forward.py's: a hot loop, inlined in both
            if nx == tx and ny == ty:
                nk = k + 1
                (ax, ay), rest = (waypoints[nk], ticks[nk][ny][nx]) if nk < n else ((0, 0), 0)
            else:
                nk, ax, ay, rest = k, tx, ty, ticks[k][ny][nx]
            if t + 1 + rest > horizon:
                continue
            if cell in count or (ci != STOP and (cell, here) in swap):
                continue  # a collision
            nd = d if ci == STOP else (ci if track else NO_DIRECTION)
            h = 0 if nk >= n else \
                rest + turns[nk][nd][(ax > nx) - (ax < nx) + 1][(ay > ny) - (ay < ny) + 1]
            if h >= INF:
                continue
            ng = g + row[ci]
            npath = path + _BYTES[ci]
            nt = t + 1
            key = (nk, nx, ny, nd, bisect_right(occupied.get(cell, empty), nt))
            if _admit(labels, key, nt, ng, npath, can_wait, wait):
                push(heap, (ng + h, npath, ng, nt, nk, nx, ny, nd))
    return None


def _admit(labels: dict, key: tuple, nt: int, ng: int, npath: bytes, can_wait: bool,
           wait: int) -> bool:
    """Keep the label ``(nt, ng, npath)`` of state ``key`` unless a stored one, waiting, is as
    good and first in command order (the comment above :func:`search_intervals`); drop the
    stored labels it makes redundant. ``True`` if it was kept."""
    stored = labels.get(key)
    if stored is None:
        labels[key] = [(nt, ng, npath)]
        return True
    for ot, og, op in stored:
        if ot == nt or (can_wait and ot < nt):
            gap = nt - ot
            wg = og + wait * gap
            # (not when the label is the stored one's own wait: it must stay)
            if wg < ng or (wg == ng and (op <= npath if not gap
                                         else op + _STOP_BYTE * gap < npath)):
                return False
    stored[:] = [(ot, og, op) for ot, og, op in stored
                 if not ((nt == ot or (can_wait and nt < ot))
                         and _covers(ng, npath, ot - nt, wait, og, op))]
    stored.append((nt, ng, npath))
    return True


def _covers(g1: int, p1: bytes, gap: int, wait: int, g2: int, p2: bytes) -> bool:
    """A label ``(g1, p1)`` waiting ``gap`` ticks is better than ``(g2, p2)``, or as good and
    first in command order (never ``p2`` itself)."""
    w = g1 + wait * gap
    return w < g2 or (w == g2 and p1 + _STOP_BYTE * gap < p2)


_BYTES = [bytes((i,)) for i in range(len(COMMANDS))]
_STOP_BYTE = bytes((STOP,))
