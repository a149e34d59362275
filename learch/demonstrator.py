"""The scripted demonstrator: a space-time planner with a driving style (DESIGN §4).

It stands in for the person of the paper's experiments (paper 3.4 and 4.1: "complete the
navigation with the same policy and not rapidly change the moving direction as a controlling
style"). It knows the agents' motion exactly (:func:`learch.world.step` is its world model) and
plans the whole episode from the current world with A* over space-time:

* When :func:`learch.world.agents_depend_on_robot` is ``False`` the agents' cells at every tick
  are fixed by the scenario, so a search state is ``(tick, robot cell, waypoint index, last
  moving direction)`` and collisions are table look-ups. Otherwise (agents that yield to the
  robot) a state is the full world key plus the last moving direction, expanded with ``step``.
* The objective is lexicographic: first the number of collisions (a collision-free plan is
  always preferred when one exists), among plans that reach every waypoint in order within the
  horizon; then the style cost below. Equal plans are broken by the fixed command order
  :data:`learch.world.COMMANDS`, tick by tick (the plan whose first differing command comes
  first in that order wins), so planning is deterministic.
* The heuristic is the exact style cost-to-go of the relaxed problem without agents and
  without the horizon (a Dijkstra over (cell, last direction) per waypoint); it is admissible
  and consistent, so the first plan found is optimal. A BFS lower bound on the remaining ticks
  prunes states that cannot finish within the horizon.

Styles (:data:`STYLES`; costs in :data:`STYLE_COSTS`):

``smooth``
    The paper's controlling style: keep moving in one direction. A move perpendicular to the
    last moving direction costs 3 extra ticks, a reversal 6, a stop 2; then fewest ticks.
``direct``
    Fewest ticks only; ties by command order.
``lining``
    Paper Fig. 5 ("a lining behavior is learned"): as ``smooth``, but a tick spent directly
    behind an agent heading the robot's way (moving, or queued behind it) is cheaper, and
    overtaking such an agent (passing it in a neighbouring lane) costs extra. The robot joins
    the line and follows rather than bypassing.

``noise`` stands in for a person's inconsistency: at each tick, with that probability, the
demonstrator takes a *safe but different* command -- valid, no collision this tick, and from
which a plan still reaches every waypoint within the horizon with no more collisions than the
current plan -- then replans. All randomness comes from ``numpy.random.default_rng(seed)``.
The episode (and the commands) end at the tick the last waypoint is reached.
"""

from __future__ import annotations

import dataclasses
import heapq
import numpy as np

from learch.demos import Demonstration, now_iso
from learch.errors import UserError
from learch.scenario import Scenario
from learch.world import (
    COMMANDS,
    DELTAS,
    DIRECTION_OF,
    Position,
    World,
    agents_depend_on_robot,
    initial_world,
    step,
    valid_commands,
)

STYLES: tuple[str, ...] = ("smooth", "direct", "lining")

_STOP = COMMANDS.index("stop")
"""Command index of ``stop``; as a *last direction* it means "none yet"."""
_NO_DIRECTION = _STOP
_INF = 10**9


class DemonstratorError(UserError):
    """A bad style or noise level, or a scenario the demonstrator cannot solve."""


@dataclasses.dataclass(frozen=True)
class StyleCosts:
    """Integer costs of one tick, by what the robot does in it."""

    tick: int
    """Every tick."""
    follow_tick: int
    """A tick directly behind an agent heading the robot's way (replaces ``tick``)."""
    stop: int
    """Extra for a stop (not charged while following)."""
    turn: int
    """Extra for a move perpendicular to the last moving direction."""
    reverse: int
    """Extra for a move opposite to the last moving direction."""
    overtake: int
    """Extra per agent heading the same way that the robot passes in a neighbouring lane."""

    @property
    def agent_terms(self) -> bool:
        return self.follow_tick != self.tick or self.overtake != 0

    @property
    def tracks_direction(self) -> bool:
        return self.turn != 0 or self.reverse != 0 or self.agent_terms


STYLE_COSTS: dict[str, StyleCosts] = {
    "smooth": StyleCosts(tick=1, follow_tick=1, stop=2, turn=3, reverse=6, overtake=0),
    "direct": StyleCosts(tick=1, follow_tick=1, stop=0, turn=0, reverse=0, overtake=0),
    "lining": StyleCosts(tick=3, follow_tick=2, stop=6, turn=9, reverse=18, overtake=12),
}


@dataclasses.dataclass(frozen=True)
class Plan:
    """The demonstrator's plan from one world to the end of the episode."""

    commands: tuple[str, ...]
    collisions: int
    """Collisions the plan incurs (0 whenever a collision-free plan exists)."""
    cost: int
    """Style cost of the plan (:data:`STYLE_COSTS`)."""
    expanded: int
    """Search states expanded to find it."""


def _turn_extra(costs: StyleCosts, last: int, move: int) -> int:
    if last == _NO_DIRECTION or last == move:
        return 0
    if last + move == 4:  # up(0)/down(4) and left(1)/right(3) are opposite
        return costs.reverse
    return costs.turn


def _headings(scenario: Scenario, before: tuple[Position, ...],
              after: tuple[Position, ...]) -> tuple[int | None, ...]:
    """The direction (command index) each agent is heading during one tick, or ``None``.

    An ``ahead`` agent always heads its way (also while it waits); a scripted one heads the
    way it moves this tick.
    """
    headings = []
    for spec, p, q in zip(scenario.agents, before, after):
        if spec.motion.kind == "ahead":
            headings.append(COMMANDS.index(spec.motion.direction))
        else:
            command = DIRECTION_OF.get((q[0] - p[0], q[1] - p[1]))
            headings.append(None if command in (None, "stop") else COMMANDS.index(command))
    return tuple(headings)


def _agent_cost(costs: StyleCosts, last: int, move: int, robot_before: Position,
                robot_after: Position, before: tuple[Position, ...],
                after: tuple[Position, ...], headings: tuple[int | None, ...]) -> tuple[int, bool]:
    """(overtake cost, following?) of one tick for the ``lining`` terms."""
    way = move if move != _STOP else last
    if way == _NO_DIRECTION:
        return 0, False
    dx, dy = DELTAS[COMMANDS[way]]
    lead = (robot_after[0] + dx, robot_after[1] + dy)
    following = False
    overtake = 0
    for p, q, heading in zip(before, after, headings):
        if heading != way:
            continue
        if q == lead:
            following = True
        if move == _STOP:
            continue
        along_before = (p[0] - robot_before[0]) * dx + (p[1] - robot_before[1]) * dy
        along_after = (q[0] - robot_after[0]) * dx + (q[1] - robot_after[1]) * dy
        side_after = abs((q[0] - robot_after[0]) * dy - (q[1] - robot_after[1]) * dx)
        side_before = abs((p[0] - robot_before[0]) * dy - (p[1] - robot_before[1]) * dx)
        if along_before >= 0 and along_after < 0 and side_before <= 1 and side_after == 1:
            overtake += costs.overtake
    return overtake, following


class _Tables:
    """Per-scenario, per-style tables: relaxed cost-to-go and, for independent agents, the
    agents' cells at every tick."""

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
        self.value = _cost_to_go(scenario, costs, self.free)
        direct = STYLE_COSTS["direct"]
        ticks = self.value if costs == direct else _cost_to_go(scenario, direct, self.free)
        self.ticks = [[[row[x][_NO_DIRECTION] for x in range(scenario.width)] for row in level]
                      for level in ticks]
        """Lower bound on the ticks to finish, ``ticks[k][y][x]`` with waypoint index ``k``."""
        self.independent = not agents_depend_on_robot(scenario)
        if self.independent:
            self._agent_tables()

    def _agent_tables(self) -> None:
        scenario = self.scenario
        world = initial_world(scenario, scenario.starts[0])
        positions = [tuple(a.position for a in world.agents)]
        for _ in range(scenario.horizon):
            # Agents do not depend on the robot here, so a robot that stays gives their motion
            # (it never reaches a waypoint: a start is never the first waypoint).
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
            self.headings.append(_headings(scenario, before, after))


def _cost_to_go(scenario: Scenario, costs: StyleCosts, free: set[Position]) -> list:
    """``value[k][y][x][d]``: cheapest style cost to reach waypoints ``k..`` in order from
    cell ``(x, y)`` with last moving direction ``d``, ignoring agents and the horizon."""
    waypoints = scenario.waypoints
    width, height = scenario.width, scenario.height
    moving = [ci for ci, c in enumerate(COMMANDS) if c in scenario.commands and ci != _STOP]
    step_cost = min(costs.tick, costs.follow_tick)
    lasts = [_NO_DIRECTION] + moving
    value = [None] * (len(waypoints) + 1)
    value[-1] = [[[0] * 5 for _ in range(width)] for _ in range(height)]
    for k in reversed(range(len(waypoints))):
        level = [[[_INF] * 5 for _ in range(width)] for _ in range(height)]
        heap: list[tuple[int, int, int, int]] = []

        def relax(cell: Position, move: int, after: int) -> None:
            dx, dy = DELTAS[COMMANDS[move]]
            px, py = cell[0] - dx, cell[1] - dy
            if (px, py) not in free:
                return
            for last in lasts:
                candidate = after + step_cost + _turn_extra(costs, last, move)
                if candidate < level[py][px][last]:
                    level[py][px][last] = candidate
                    if last != _NO_DIRECTION:
                        heapq.heappush(heap, (candidate, px, py, last))

        target = waypoints[k]
        following = value[k + 1]
        for move in moving:
            if following[target[1]][target[0]][move] < _INF:
                relax(target, move, following[target[1]][target[0]][move])
        while heap:
            val, x, y, last = heapq.heappop(heap)
            if val > level[y][x][last] or (x, y) == target:
                continue  # stale, or entering the target advances to the next waypoint
            relax((x, y), last, val)
        value[k] = level
    return value


class Demonstrator:
    """A scripted expert with a driving style and a noise level (see the module docstring).

    ``demonstrate`` is a pure function of its arguments; ``act`` keeps the last plan so that a
    policy following it costs one dictionary look-up per tick.
    """

    def __init__(self, style: str = "smooth", noise: float = 0.0):
        if style not in STYLES:
            raise DemonstratorError(f"style: unknown style {style!r} (use {', '.join(STYLES)})")
        if isinstance(noise, bool) or not isinstance(noise, (int, float)) or not 0 <= noise <= 1:
            raise DemonstratorError(f"noise: must be a number in [0, 1], got {noise!r}")
        self.style = style
        self.noise = float(noise)
        self.costs = STYLE_COSTS[style]
        self._tables: dict[Scenario, _Tables] = {}
        self._act_scenario: Scenario | None = None
        self._act_plan: dict[tuple, str] = {}

    def __repr__(self) -> str:
        return f"Demonstrator(style={self.style!r}, noise={self.noise})"

    @property
    def source(self) -> str:
        return f"expert:{self.style}"

    # ----------------------------------------------------------------------------------------
    # Public API

    def demonstrate(self, scenario: Scenario, start: Position | None = None, seed: int = 0,
                    created: str | None = None) -> Demonstration:
        """One demonstration from ``start`` (``None``: drawn from ``scenario.starts`` by the
        seed). Raises :class:`DemonstratorError` when no plan reaches every waypoint in time."""
        rng = np.random.default_rng(seed)
        if start is None:
            start = scenario.starts[int(rng.integers(len(scenario.starts)))]
        start = (int(start[0]), int(start[1]))
        world = initial_world(scenario, start)
        last = _NO_DIRECTION
        plan = self.plan(world, last_direction=None)
        if plan is None:
            raise DemonstratorError(
                f"scenario {scenario.name!r}: no plan from start {list(start)} reaches every "
                f"waypoint within the horizon ({scenario.horizon} ticks)"
            )
        remaining = list(plan.commands)
        remaining_collisions = plan.collisions
        commands: list[str] = []
        while not world.done:
            if not remaining:
                raise RuntimeError(f"plan on {scenario.name!r} ended before the last waypoint")
            command = remaining.pop(0)
            if self.noise > 0 and rng.random() < self.noise:
                alternative = self._noisy(world, last, command, remaining_collisions, rng)
                if alternative is not None:
                    command, plan = alternative
                    remaining = list(plan.commands)
                    remaining_collisions = plan.collisions
            before = world.collisions
            world = step(world, command)
            remaining_collisions -= world.collisions - before
            commands.append(command)
            if command != "stop":
                last = COMMANDS.index(command)
        return Demonstration(
            scenario=scenario,
            start=start,
            commands=tuple(commands),
            source=self.source,
            seed=int(seed),
            created=now_iso() if created is None else created,
        )

    def act(self, world: World) -> str:
        """The demonstrator's command in ``world`` (a policy for evaluation and the app).

        Follows the cached plan while the world is one it predicted; otherwise replans from
        ``world`` (last direction: ``world.last_command``). When no plan reaches every
        waypoint in time, takes the valid command that avoids a collision this tick and gets
        closest to the remaining waypoints (ties by command order).
        """
        if world.done:
            return "stop"
        key = world.key()
        if self._act_scenario is world.scenario and key in self._act_plan:
            return self._act_plan[key]
        last = world.last_command if world.last_command not in (None, "stop") else None
        plan = self.plan(world, last_direction=last)
        if plan is None:
            return self._fallback(world)
        self._act_scenario = world.scenario
        self._act_plan = {}
        current = world
        for command in plan.commands:
            self._act_plan[current.key()] = command
            current = step(current, command)
        return plan.commands[0]

    def plan(self, world: World, last_direction: str | None = None) -> Plan | None:
        """The optimal plan from ``world`` to the last waypoint, or ``None`` if none exists
        within the horizon. ``last_direction`` is the robot's last moving command, if any."""
        if world.done:
            return Plan(commands=(), collisions=0, cost=0, expanded=0)
        tables = self._tables_for(world.scenario)
        last = _NO_DIRECTION if last_direction in (None, "stop") else COMMANDS.index(last_direction)
        if not self.costs.tracks_direction:
            last = _NO_DIRECTION
        if tables.independent:
            return _search_independent(tables, world, last)
        return _search_worlds(tables, world, last)

    # ----------------------------------------------------------------------------------------

    def _tables_for(self, scenario: Scenario) -> _Tables:
        tables = self._tables.get(scenario)
        if tables is None:
            if len(self._tables) >= 8:
                self._tables.clear()
            tables = self._tables[scenario] = _Tables(scenario, self.costs)
        return tables

    def _noisy(self, world: World, last: int, planned: str, remaining_collisions: int,
               rng: np.random.Generator) -> tuple[str, Plan] | None:
        """A safe command other than ``planned`` and the plan from the world after it, or ``None``."""
        candidates = [c for c in valid_commands(world) if c != planned]
        for index in rng.permutation(len(candidates)):
            command = candidates[int(index)]
            after = step(world, command)
            if after.collisions > world.collisions:
                continue
            if after.done:
                return command, Plan(commands=(), collisions=0, cost=0, expanded=0)
            new_last = last if command == "stop" else COMMANDS.index(command)
            plan = self.plan(after, None if new_last == _NO_DIRECTION else COMMANDS[new_last])
            if plan is not None and plan.collisions <= remaining_collisions:
                return command, plan
        return None

    def _fallback(self, world: World) -> str:
        tables = self._tables_for(world.scenario)
        best = None
        for command in valid_commands(world):
            after = step(world, command)
            x, y = after.robot
            k = min(after.waypoint_index, len(tables.ticks) - 1)
            score = (after.collisions - world.collisions, tables.ticks[k][y][x])
            if best is None or score < best[0]:
                best = (score, command)
        return best[1]


# --------------------------------------------------------------------------------------------
# Search


def _search_independent(tables: _Tables, world: World, last: int) -> Plan | None:
    """A* over (tick, robot cell, waypoint index, last direction) with agent cells from tables."""
    scenario = tables.scenario
    costs = tables.costs
    waypoints = scenario.waypoints
    n = len(waypoints)
    horizon = scenario.horizon
    free, moves, value, ticks = tables.free, tables.moves, tables.value, tables.ticks
    track = costs.tracks_direction
    agent_terms = costs.agent_terms
    start = (world.tick, world.robot, world.waypoint_index, last)
    x0, y0 = world.robot
    h0 = value[start[2]][y0][x0][last]
    if h0 >= _INF or world.tick + ticks[start[2]][y0][x0] > horizon:
        return None
    heap: list = [(0, h0, b"", 0, start)]
    best: dict[tuple, tuple] = {start: (0, h0, b"")}
    closed: set[tuple] = set()
    expanded = 0
    while heap:
        c, f, path, g, node = heapq.heappop(heap)
        if node in closed:
            continue
        closed.add(node)
        expanded += 1
        t, cell, k, d = node
        if k == n:
            return Plan(tuple(COMMANDS[i] for i in path), c, g, expanded)
        if t >= horizon:
            continue
        count, swaps = tables.after_count[t], tables.swaps[t]
        target = waypoints[k]
        nt = t + 1
        for ci, dx, dy in moves:
            nc = (cell[0] + dx, cell[1] + dy)
            if nc not in free:
                continue
            nk = k + 1 if nc == target else k
            nx, ny = nc
            if nk < n and nt + ticks[nk][ny][nx] > horizon:
                continue
            if ci == _STOP:
                dc = count.get(nc, 0)
                nd = d
                cost = costs.tick + costs.stop
            else:
                dc = count.get(nc, 0) + swaps.get((nc, cell), 0)
                nd = ci if track else _NO_DIRECTION
                cost = costs.tick + _turn_extra(costs, d, ci)
            if agent_terms:
                overtake, following = _agent_cost(
                    costs, d, ci, cell, nc, tables.positions[t], tables.positions[nt],
                    tables.headings[t],
                )
                if following:
                    cost += costs.follow_tick - costs.tick - (costs.stop if ci == _STOP else 0)
                cost += overtake
            h = value[nk][ny][nx][nd]
            if h >= _INF:
                continue
            child = (nt, nc, nk, nd)
            if child in closed:
                continue
            ng = g + cost
            key = (c + dc, ng + h, path + bytes((ci,)))
            old = best.get(child)
            if old is not None and old <= key:
                continue
            best[child] = key
            heapq.heappush(heap, (key[0], key[1], key[2], ng, child))
    return None


def _search_worlds(tables: _Tables, world: World, last: int) -> Plan | None:
    """A* over (world key, last direction), expanding with :func:`learch.world.step`."""
    scenario = tables.scenario
    costs = tables.costs
    n = len(scenario.waypoints)
    horizon = scenario.horizon
    value, ticks = tables.value, tables.ticks
    track = costs.tracks_direction
    x0, y0 = world.robot
    h0 = value[world.waypoint_index][y0][x0][last]
    if h0 >= _INF or world.tick + ticks[world.waypoint_index][y0][x0] > horizon:
        return None
    start = (world.key(), last)
    counter = 0
    heap: list = [(0, h0, b"", counter, 0, world, last)]
    best: dict[tuple, tuple] = {start: (0, h0, b"")}
    closed: set[tuple] = set()
    expanded = 0
    while heap:
        c, f, path, _, g, current, d = heapq.heappop(heap)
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
            nd = d if ci == _STOP else (ci if track else _NO_DIRECTION)
            h = value[nk][ny][nx][nd]
            if h >= _INF:
                continue
            child = (after.key(), nd)
            if child in closed:
                continue
            if ci == _STOP:
                cost = costs.tick + costs.stop
            else:
                cost = costs.tick + _turn_extra(costs, d, ci)
            if costs.agent_terms:
                positions = tuple(a.position for a in after.agents)
                overtake, following = _agent_cost(
                    costs, d, ci, current.robot, after.robot, before, positions,
                    _headings(scenario, before, positions),
                )
                if following:
                    cost += costs.follow_tick - costs.tick - (costs.stop if ci == _STOP else 0)
                cost += overtake
            ng = g + cost
            key = (c + after.collisions - current.collisions, ng + h, path + bytes((ci,)))
            old = best.get(child)
            if old is not None and old <= key:
                continue
            best[child] = key
            counter += 1
            heapq.heappush(heap, (key[0], key[1], key[2], counter, ng, after, nd))
    return None


__all__ = [
    "STYLES",
    "STYLE_COSTS",
    "Demonstrator",
    "DemonstratorError",
    "Plan",
    "StyleCosts",
]
