"""The scripted demonstrator: a space-time planner with a driving style (DESIGN §4).

It stands in for the person of the paper's experiments (paper 3.4 and 4.1: "complete the
navigation with the same policy and not rapidly change the moving direction as a controlling
style"). It knows the agents' motion exactly (:func:`learch.core.world.step` is its world model) and
plans the whole rest of the episode from the current world.

Objective, lexicographic: first the number of collisions (a collision-free plan is always taken
when one exists), among plans that reach every waypoint in order within the horizon; then the
style cost below. Equal plans are broken by the fixed command order
:data:`learch.core.world.COMMANDS`, tick by tick (the plan whose first differing command comes first
in that order wins), so planning is deterministic. The plan, and the episode, end at the tick
the last waypoint is reached.

Search, exact in both cases:

* When :func:`learch.core.world.agents_depend_on_robot` is ``False`` the agents' cells at every tick
  are fixed by the scenario, and the state is ``(tick, robot cell, waypoint index, last moving
  direction)``. A backward dynamic programme over all such states (numpy, once per scenario and
  style) gives the exact cost-to-go; any plan is then read off it in ``O(ticks)``, which makes
  replanning (noise, :meth:`Demonstrator.act` on arbitrary worlds) nearly free.
* Otherwise (agents that yield to the robot) the state is the full world key plus the last
  moving direction, and A* expands it with ``step``. Its heuristic is the exact style
  cost-to-go of the problem without agents and horizon (a Dijkstra over (cell, last direction)
  per waypoint), admissible and consistent; a BFS bound on the remaining ticks prunes states
  that cannot finish in time.

Styles (:data:`STYLES`; integer costs in :data:`STYLE_COSTS`):

``smooth``
    The paper's controlling style: keep moving in one direction. Each tick costs 1; a move
    perpendicular to the last moving direction 6 more, a reversal 10 more, a stop 1 more. A
    turn thus outweighs waiting a few ticks (on the bundled scenarios smooth changes direction
    a third less often than direct, for 2% more ticks).
``direct``
    Fewest ticks only (each tick costs 1); ties by command order.
``lining``
    Paper Fig. 5 ("a lining behavior is learned ... follow the movers ahead ... instead of
    trying to bypass"): as ``smooth``, plus 2 per tick spent moving alongside an agent heading
    the same way in a neighbouring lane and 6 per such agent overtaken; waiting directly behind
    an agent heading the robot's way costs no stop penalty. The robot joins the line early and
    follows.

``noise`` stands in for a person's inconsistency: at each tick, with that probability, the
demonstrator takes a *safe but different* command -- valid, no collision this tick, and from
which a plan still reaches every waypoint within the horizon with no more collisions than the
current plan -- then replans. All randomness comes from ``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

import dataclasses
import functools
import heapq

import numpy as np

from learch.demos.files import Demonstration, now_iso
from learch.core.errors import UserError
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
    valid_commands,
)

STYLES: tuple[str, ...] = ("smooth", "direct", "lining")

_STOP = COMMANDS.index("stop")
_NONE = _STOP
"""As a *last direction*, the index of ``stop`` means "no move yet"."""
_INF = 10**15
_BIG = 10**7
"""Weight of one collision in a plan's value: more than any plan's style cost."""


class DemonstratorError(UserError):
    """A bad style or noise level, or a scenario the demonstrator cannot solve."""


@dataclasses.dataclass(frozen=True)
class StyleCosts:
    """Integer costs of one tick, by what the robot does in it."""

    tick: int
    stop: int
    """Extra for a stop (``lining``: not while waiting behind an agent heading its way)."""
    turn: int
    """Extra for a move perpendicular to the last moving direction."""
    reverse: int
    """Extra for a move opposite to the last moving direction."""
    beside: int = 0
    """Extra per agent heading the robot's way in a neighbouring lane, level with it after
    the move."""
    overtake: int = 0
    """Extra per agent heading the robot's way that the robot passes in a neighbouring lane."""

    @property
    def agent_terms(self) -> bool:
        return self.beside != 0 or self.overtake != 0

    @property
    def tracks_direction(self) -> bool:
        return self.turn != 0 or self.reverse != 0 or self.agent_terms


STYLE_COSTS: dict[str, StyleCosts] = {
    "smooth": StyleCosts(tick=1, stop=1, turn=6, reverse=10),
    "direct": StyleCosts(tick=1, stop=0, turn=0, reverse=0),
    "lining": StyleCosts(tick=1, stop=1, turn=6, reverse=10, beside=2, overtake=6),
}


@dataclasses.dataclass(frozen=True)
class Plan:
    """The demonstrator's plan from one world to the end of the episode."""

    commands: tuple[str, ...]
    collisions: int
    """Collisions the plan incurs (0 whenever a collision-free plan exists)."""
    cost: int
    """Style cost of the plan (:data:`STYLE_COSTS`)."""
    expanded: int = 0
    """States expanded by A* (0 when read off the space-time table)."""


# --------------------------------------------------------------------------------------------
# Costs of one tick (shared by the table, its read-out and A*)


def _turn_extra(costs: StyleCosts, last: int, move: int) -> int:
    if last == _NONE or last == move:
        return 0
    if last + move == 4:  # up(0)/down(4) and left(1)/right(3) are opposite
        return costs.reverse
    return costs.turn


def _headings(scenario: Scenario, before: tuple[Position, ...],
              after: tuple[Position, ...]) -> tuple[int | None, ...]:
    """The direction (command index) each agent heads during one tick, or ``None``.

    An ``ahead`` agent always heads its way (also while it waits); a scripted one heads the
    way it moves this tick.
    """
    headings = []
    for spec, p, q in zip(scenario.agents, before, after):
        if spec.motion.kind == "ahead":
            headings.append(COMMANDS.index(spec.motion.direction))
        else:
            command = DIRECTION_OF.get((q[0] - p[0], q[1] - p[1]), "stop")
            headings.append(None if command == "stop" else COMMANDS.index(command))
    return tuple(headings)


def _pair_penalty(costs: StyleCosts, move: int, robot: Position, robot_after: Position,
                  p: Position, q: Position) -> int:
    """``lining`` penalty for one agent heading ``move`` that goes ``p -> q`` while the robot
    goes ``robot -> robot_after``. Non-zero only when ``q`` is in a lane next to the robot's,
    level with ``robot_after`` or one cell behind it."""
    if abs(q[0] - p[0]) + abs(q[1] - p[1]) > 1:
        return 0  # a respawn jump
    dx, dy = DELTAS[COMMANDS[move]]
    along_after = (q[0] - robot_after[0]) * dx + (q[1] - robot_after[1]) * dy
    side_after = abs((q[0] - robot_after[0]) * dy - (q[1] - robot_after[1]) * dx)
    if side_after != 1:
        return 0
    penalty = costs.beside if along_after == 0 else 0
    along_before = (p[0] - robot[0]) * dx + (p[1] - robot[1]) * dy
    side_before = abs((p[0] - robot[0]) * dy - (p[1] - robot[1]) * dx)
    if along_before >= 0 and along_after < 0 and side_before <= 1:
        penalty += costs.overtake
    return penalty


def _tick_cost(costs: StyleCosts, last: int, move: int, robot: Position, robot_after: Position,
               before: tuple[Position, ...], after: tuple[Position, ...],
               headings: tuple[int | None, ...]) -> int:
    """Style cost of one tick: ``move`` (a command index) from ``robot`` after ``last``."""
    if move == _STOP:
        cost = costs.tick + costs.stop
        if costs.agent_terms and last != _NONE:
            dx, dy = DELTAS[COMMANDS[last]]
            lead = (robot[0] + dx, robot[1] + dy)
            if any(h == last and q == lead for q, h in zip(after, headings)):
                cost -= costs.stop
        return cost
    cost = costs.tick + _turn_extra(costs, last, move)
    if costs.agent_terms:
        for p, q, h in zip(before, after, headings):
            if h == move:
                cost += _pair_penalty(costs, move, robot, robot_after, p, q)
    return cost


# --------------------------------------------------------------------------------------------
# Per-scenario tables


class _Tables:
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
        direct = _relaxed_cost_to_go(scenario, STYLE_COSTS["direct"], self.free)
        self.ticks = [[[row[x][_NONE] for x in range(scenario.width)] for row in level]
                      for level in direct]
        """Lower bound on the ticks to finish, ``ticks[k][y][x]`` with waypoint index ``k``."""
        self.independent = not agents_depend_on_robot(scenario)
        if self.independent:
            self._agent_tables()
            self.table = _space_time_cost_to_go(self)
            """``table[t, k, y, x, d]``: exact value (collisions * _BIG + style cost) of the
            best way to finish from that state, ``_INF`` when none finishes in time."""

    @functools.cached_property
    def value(self) -> list:
        """A*'s heuristic: the relaxed cost-to-go ``value[k][y][x][d]``."""
        return _relaxed_cost_to_go(self.scenario, self.costs, self.free)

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
            self.headings.append(_headings(scenario, before, after))

    def collisions(self, t: int, robot: Position, robot_after: Position) -> int:
        """Collisions of the robot going ``robot -> robot_after`` during tick ``t``."""
        count = self.after_count[t].get(robot_after, 0)
        if robot_after != robot:
            count += self.swaps[t].get((robot_after, robot), 0)
        return count


def _relaxed_cost_to_go(scenario: Scenario, costs: StyleCosts, free: set[Position]) -> list:
    """``value[k][y][x][d]``: cheapest style cost to reach waypoints ``k..`` in order from
    cell ``(x, y)`` with last moving direction ``d``, ignoring agents and the horizon."""
    waypoints = scenario.waypoints
    width, height = scenario.width, scenario.height
    moving = [ci for ci, c in enumerate(COMMANDS) if c in scenario.commands and ci != _STOP]
    lasts = [_NONE] + moving
    value: list = [None] * (len(waypoints) + 1)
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
                candidate = after + costs.tick + _turn_extra(costs, last, move)
                if candidate < level[py][px][last]:
                    level[py][px][last] = candidate
                    if last != _NONE:
                        heapq.heappush(heap, (candidate, px, py, last))

        target = waypoints[k]
        following = value[k + 1][target[1]][target[0]]
        for move in moving:
            if following[move] < _INF:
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


def _lining_arrays(tables: _Tables, t: int) -> tuple[dict[int, np.ndarray], np.ndarray]:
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
        # neighbouring lane (see _pair_penalty): four candidate cells for the robot.
        for side in (-1, 1):
            for back in (0, 1):
                robot_after = (q[0] + side * dy + back * dx, q[1] + side * dx + back * dy)
                x, y = robot_after[0] - dx, robot_after[1] - dy
                if (x, y) in tables.free and robot_after in tables.free:
                    penalty[heading][y, x] += _pair_penalty(
                        costs, heading, (x, y), robot_after, p, q
                    )
    return penalty, queued


def _space_time_cost_to_go(tables: _Tables) -> np.ndarray:
    """Backward dynamic programme over ``(tick, waypoint index, y, x, last direction)``."""
    scenario, costs = tables.scenario, tables.costs
    horizon, waypoints = scenario.horizon, scenario.waypoints
    n, height, width = len(waypoints), scenario.height, scenario.width
    free = ~scenario.obstacles
    table = np.empty((horizon + 1, n + 1, height, width, 5), np.int64)
    table[horizon] = _INF
    table[horizon, n] = 0
    targets = {ci: _shifted(free, dx, dy, False, 0) for ci, dx, dy in tables.moves}
    turns = {
        ci: np.array([_turn_extra(costs, last, ci) for last in range(5)], np.int64)
        for ci, _, _ in tables.moves
    }
    track = costs.tracks_direction
    for t in reversed(range(horizon)):
        following = table[t + 1]
        best = np.full((n + 1, height, width, 5), _INF, np.int64)
        count = np.zeros((height, width), np.int64)
        for q in tables.positions[t + 1]:
            count[q[1], q[0]] += 1
        swap = {ci: np.zeros((height, width), np.int64) for ci, _, _ in tables.moves}
        for p, q in zip(tables.positions[t], tables.positions[t + 1]):
            command = DIRECTION_OF.get((p[0] - q[0], p[1] - q[1]))
            if command not in (None, "stop") and COMMANDS.index(command) in swap:
                swap[COMMANDS.index(command)][q[1], q[0]] += 1
        if costs.agent_terms:
            penalty, queued = _lining_arrays(tables, t)
        for ci, dx, dy in tables.moves:
            after = _shifted(following, dx, dy, _INF, 1)
            after[:, ~targets[ci], :] = _INF
            for k, (wx, wy) in enumerate(waypoints):
                if scenario.in_bounds((wx - dx, wy - dy)):
                    after[k, wy - dy, wx - dx, :] = following[k + 1, wy, wx, :]
            collisions = _shifted(count, dx, dy, 0, 0) + swap[ci] * (ci != _STOP)
            if ci == _STOP:
                extra = np.broadcast_to(
                    (costs.tick + costs.stop + _BIG * collisions)[:, :, None], (height, width, 5)
                )
                if costs.agent_terms:
                    extra = extra - costs.stop * queued
                candidate = after + extra[None]
            else:
                extra = costs.tick + _BIG * collisions
                if costs.agent_terms:
                    extra = extra + penalty[ci]
                nd = ci if track else _NONE
                candidate = (after[..., nd] + extra[None])[..., None] + turns[ci]
            np.minimum(best, candidate, out=best)
        np.minimum(best, _INF, out=best)
        best[n] = 0
        table[t] = best
    return table


# --------------------------------------------------------------------------------------------
# The demonstrator


class Demonstrator:
    """A scripted expert with a driving style and a noise level (see the module docstring).

    ``demonstrate`` is a function of its arguments only; the object caches per-scenario tables
    and, for ``act``, the last plan, so a policy following its plan costs one look-up per tick.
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

    def with_noise(self, noise: float) -> "Demonstrator":
        """The same style at another noise level, sharing this one's per-scenario tables."""
        other = Demonstrator(self.style, noise)
        other._tables = self._tables
        return other

    @property
    def source(self) -> str:
        """The demonstrations' source, ``expert:<style>``."""
        return f"expert:{self.style}"

    def demonstrate(self, scenario: Scenario, start: Position | None = None, seed: int = 0,
                    created: str | None = None) -> Demonstration:
        """One demonstration from ``start`` (``None``: drawn from ``scenario.starts`` by the
        seed); ``created`` defaults to now. Raises :class:`DemonstratorError` when no plan
        reaches every waypoint within the horizon."""
        rng = np.random.default_rng(seed)
        if start is None:
            start = scenario.starts[int(rng.integers(len(scenario.starts)))]
        world = initial_world(scenario, start)
        start_cell = world.robot
        last: str | None = None
        plan = self.plan(world, last)
        if plan is None:
            raise DemonstratorError(
                f"{scenario.source}: no plan from start {list(world.robot)} reaches every "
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
                last = command
        return Demonstration(
            scenario=scenario,
            start=start_cell,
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
        plan = self.plan(world, world.last_command)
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
        """The optimal plan from ``world`` to the last waypoint, or ``None`` if none finishes
        within the horizon. ``last_direction`` is the robot's last moving command, if any."""
        if world.done:
            return Plan(commands=(), collisions=0, cost=0)
        tables = self._tables_for(world.scenario)
        last = _NONE
        if last_direction not in (None, "stop") and self.costs.tracks_direction:
            last = COMMANDS.index(last_direction)
        if world.tick >= world.scenario.horizon:
            return None
        if tables.independent:
            return _read_plan(tables, world, last)
        return _search_worlds(tables, world, last)

    # ----------------------------------------------------------------------------------------

    def _tables_for(self, scenario: Scenario) -> _Tables:
        tables = self._tables.get(scenario)
        if tables is None:
            if len(self._tables) >= 2:  # a space-time table is tens of MB on large worlds
                self._tables.pop(next(iter(self._tables)))
            tables = self._tables[scenario] = _Tables(scenario, self.costs)
        return tables

    def _noisy(self, world: World, last: str | None, planned: str, remaining_collisions: int,
               rng: np.random.Generator) -> tuple[str, Plan] | None:
        """A safe command other than ``planned`` and the plan from the world after it."""
        candidates = [c for c in valid_commands(world) if c != planned]
        for index in rng.permutation(len(candidates)):
            command = candidates[int(index)]
            after = step(world, command)
            if after.collisions > world.collisions:
                continue
            plan = self.plan(after, last if command == "stop" else command)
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
# Reading a plan off the table; A* over worlds


def _read_plan(tables: _Tables, world: World, last: int) -> Plan | None:
    """Follow the space-time table from ``world``: at each tick the first command, in
    :data:`COMMANDS` order, whose value equals the table's."""
    table, costs = tables.table, tables.costs
    waypoints, free, n = tables.scenario.waypoints, tables.free, len(tables.scenario.waypoints)
    t, robot, k, d = world.tick, world.robot, world.waypoint_index, last
    total = int(table[t, k, robot[1], robot[0], d])
    if total >= _INF:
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
            nd = d if ci == _STOP else (ci if track else _NONE)
            step_value = _BIG * tables.collisions(t, robot, robot_after) + _tick_cost(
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
    return Plan(tuple(commands), collisions=total // _BIG, cost=total % _BIG)


def _search_worlds(tables: _Tables, world: World, last: int) -> Plan | None:
    """A* over (world key, last direction), expanding with :func:`learch.core.world.step`."""
    scenario, costs = tables.scenario, tables.costs
    n, horizon = len(scenario.waypoints), scenario.horizon
    value, ticks = tables.value, tables.ticks
    track = costs.tracks_direction
    x0, y0 = world.robot
    h0 = value[world.waypoint_index][y0][x0][last]
    if h0 >= _INF or world.tick + ticks[world.waypoint_index][y0][x0] > horizon:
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
            nd = d if ci == _STOP else (ci if track else _NONE)
            h = value[nk][ny][nx][nd]
            child = (after.key(), nd)
            if h >= _INF or child in closed:
                continue
            positions = tuple(a.position for a in after.agents)
            cost = _tick_cost(costs, d, ci, current.robot, after.robot, before, positions,
                              _headings(scenario, before, positions))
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
