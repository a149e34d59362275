"""The scripted demonstrator: a space-time planner with a driving style (docs/design.md §4).

It stands in for the person of the paper's experiments (paper 3.4 and 4.1: "complete the
navigation with the same policy and not rapidly change the moving direction as a controlling
style"). It knows the agents' motion exactly (:func:`learch.core.world.step` is its world model) and
plans the whole rest of the episode from the current world.

Objective, lexicographic: first the number of collisions (a collision-free plan is always taken
when one exists), among plans that reach every waypoint in order within the horizon; then the
style cost (:mod:`learch.expert.costs`: ``smooth``, ``direct``, ``lining``). Equal plans are
broken by the fixed command order :data:`learch.core.world.COMMANDS`, tick by tick (the plan
whose first differing command comes first in that order wins), so planning is deterministic.
The plan, and the episode, end at the tick the last waypoint is reached.

Search, exact in both cases:

* When :func:`learch.core.world.agents_depend_on_robot` is ``False`` the agents' cells at
  every tick are known (:class:`learch.expert.spacetime.AgentTracks`). On small worlds the plan
  is read off a backward dynamic programme over ``(tick, robot cell, waypoint index, last
  moving direction)`` (:mod:`learch.expert.spacetime`), once over every state, per scenario
  and style, which makes replanning (noise, :meth:`Demonstrator.act` on arbitrary worlds) free.
  On big worlds (more than :data:`learch.expert.tables.FULL_TABLE_STATES` states) an A* search
  forward over the same states from the world asked about (:mod:`learch.expert.forward`)
  expands little more than the plan's own states; past :data:`SEARCH_LIMIT` states (no plan,
  or every collision-free plan blocked) the programme runs over a window of ticks from that
  world instead (:meth:`learch.expert.tables.ScenarioTables.table_for`). A demonstration on
  such a scenario follows the robot alone (the tracks give its collisions), without stepping
  whole worlds.
* Otherwise (agents that yield to the robot) A* over full worlds (:mod:`learch.expert.astar`).

``noise`` stands in for a person's inconsistency: at each tick, with that probability, the
demonstrator takes a *safe but different* command -- valid, no collision this tick, and from
which a plan still reaches every waypoint within the horizon with no more collisions than the
current plan -- then replans. All randomness comes from ``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from learch.core.errors import UserError
from learch.core.scenario import Scenario
from learch.core.world import COMMANDS, Position, World, initial_world, moved, step, valid_commands
from learch.core.world import _advance_waypoints as advance_waypoints
from learch.demos.files import Demonstration, now_iso
from learch.expert.astar import search_worlds
from learch.expert.forward import TooManyStates, search_tracks
from learch.expert.sipp import search_intervals
from learch.expert.costs import (
    NO_DIRECTION,
    STYLE_COSTS,
    STYLES,
    Plan,
    StyleCosts,
    split_value,
)
from learch.expert.tables import ScenarioTables, plan_steps, read_plan

SEARCH_LIMIT = 20_000
"""States the forward search may expand before the space-time table answers instead (a plan
on the biggest generated worlds expands a few thousand)."""

__all__ = ["STYLES", "STYLE_COSTS", "Demonstrator", "DemonstratorError", "Plan", "StyleCosts"]


class DemonstratorError(UserError):
    """A bad style or noise level, or a scenario the demonstrator cannot solve."""


SEARCHES = ("forward", "intervals")
"""How big worlds with robot-independent agents are planned: ``forward``, the space-time A*
(:mod:`learch.expert.forward`, the default: faster on every world measured), or
``intervals``, the search over safe intervals (:mod:`learch.expert.sipp`; the same plans, the
forward search where it gives none: ``lining``, plans that must collide)."""


class Demonstrator:
    """A scripted expert with a driving style and a noise level (see the module docstring).

    ``demonstrate`` is a function of its arguments only; the object caches per-scenario tables
    and, for ``act``, the last plan, so a policy following its plan costs one look-up per tick.
    """

    def __init__(self, style: str = "smooth", noise: float = 0.0, search: str = "forward"):
        if style not in STYLES:
            raise DemonstratorError(f"style: unknown style {style!r} (use {', '.join(STYLES)})")
        if search not in SEARCHES:
            raise DemonstratorError(f"search: unknown search {search!r} "
                                    f"(use {', '.join(SEARCHES)})")
        self.search = search
        if isinstance(noise, bool) or not isinstance(noise, (int, float)) or not 0 <= noise <= 1:
            raise DemonstratorError(f"noise: must be a number in [0, 1], got {noise!r}")
        self.style = style
        self.noise = float(noise)
        self.costs = STYLE_COSTS[style]
        self._tables: dict[Scenario, ScenarioTables] = {}
        self._act_scenario: Scenario | None = None
        self._act_plan: dict[tuple, str] = {}

    def __repr__(self) -> str:
        return f"Demonstrator(style={self.style!r}, noise={self.noise})"

    def with_noise(self, noise: float) -> "Demonstrator":
        """The same style at another noise level, sharing this one's per-scenario tables."""
        other = Demonstrator(self.style, noise, self.search)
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
        world = self._robot_only(world)
        last: str | None = None
        steps = self._steps(world, last)
        if steps is None:
            raise DemonstratorError(
                f"{scenario.source}: no plan from start {list(world.robot)} reaches every "
                f"waypoint within the horizon ({scenario.horizon} ticks)"
            )
        remaining_collisions, remaining = steps
        commands: list[str] = []
        while not world.done:
            command = next(remaining, None)
            if command is None:
                raise RuntimeError(f"plan on {scenario.name!r} ended before the last waypoint")
            if self.noise > 0 and rng.random() < self.noise:
                alternative = self._noisy(world, last, command, remaining_collisions, rng)
                if alternative is not None:
                    command, (remaining_collisions, remaining) = alternative
            before = world.collisions
            world = self._advance(world, command)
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
        if world.tick >= world.scenario.horizon:
            return None
        tables, last = self._tables_for(world.scenario), self._last_index(last_direction)
        if self._reads_table(tables):
            return read_plan(tables, world, last)
        if tables.independent:
            return self._forward(tables, world, last)
        return search_worlds(tables, world, last)

    def _steps(self, world: World, last_direction: str | None
               ) -> tuple[int, Iterator[str]] | None:
        """The collisions of :meth:`plan` and its commands, read as they are taken."""
        if world.done or world.tick >= world.scenario.horizon:
            plan = self.plan(world, last_direction)
            return None if plan is None else (plan.collisions, iter(plan.commands))
        tables, last = self._tables_for(world.scenario), self._last_index(last_direction)
        if self._reads_table(tables):
            steps = plan_steps(tables, world, last)
            return None if steps is None else (split_value(steps[0])[0], steps[1])
        plan = (self._forward if tables.independent else search_worlds)(tables, world, last)
        return None if plan is None else (plan.collisions, iter(plan.commands))

    def _forward(self, tables: ScenarioTables, world: World, last: int) -> Plan | None:
        """The forward search (:func:`learch.expert.forward.search_tracks`); past
        :data:`SEARCH_LIMIT` states the space-time table's plan (the same, by another road).
        Every plan's states are remembered (:attr:`ScenarioTables.known_plans`), so replanning
        after a deviation stops once it rejoins a plan found before."""
        known = tables.known_plans
        try:
            plan = None
            if self.search == "intervals":  # None where it does not answer: forward search
                plan = search_intervals(tables, world, last, limit=SEARCH_LIMIT, known=known)
            if plan is None:
                plan = search_tracks(tables, world, last, limit=SEARCH_LIMIT, known=known)
        except TooManyStates:
            plan = read_plan(tables, world, last)
        if plan is not None:
            known.add(tables, world, last, plan)
        return plan

    def _reads_table(self, tables: ScenarioTables) -> bool:
        """Plans are read off the space-time table: robot-independent agents on a small world
        (one table over every state answers every question); big worlds search forward."""
        return tables.independent and tables.full

    def _last_index(self, last_direction: str | None) -> int:
        if last_direction not in (None, "stop") and self.costs.tracks_direction:
            return COMMANDS.index(last_direction)
        return NO_DIRECTION

    # ----------------------------------------------------------------------------------------

    def _tables_for(self, scenario: Scenario) -> ScenarioTables:
        tables = self._tables.get(scenario)
        if tables is None:
            if len(self._tables) >= 2:  # a space-time table is tens of MB on large worlds
                self._tables.pop(next(iter(self._tables)))
            tables = self._tables[scenario] = ScenarioTables(scenario, self.costs)
        return tables

    def _noisy(self, world: World, last: str | None, planned: str, remaining_collisions: int,
               rng: np.random.Generator) -> tuple[str, tuple[int, Iterator[str]]] | None:
        """A safe command other than ``planned`` and the plan from the world after it."""
        candidates = [c for c in valid_commands(world) if c != planned]
        for index in rng.permutation(len(candidates)):
            command = candidates[int(index)]
            after = self._advance(world, command)
            if after.collisions > world.collisions:
                continue
            steps = self._steps(after, last if command == "stop" else command)
            if steps is not None and steps[0] <= remaining_collisions:
                return command, steps
        return None

    def _robot_only(self, world: World) -> World:
        """``world`` without its agents when the tables know them (robot-independent agents),
        so a demonstration follows the robot only (:meth:`_advance`)."""
        if not world.agents or not self._tables_for(world.scenario).independent:
            return world
        return World(scenario=world.scenario, tick=world.tick, robot=world.robot,
                     waypoint_index=world.waypoint_index, collisions=world.collisions)

    def _advance(self, world: World, command: str) -> World:
        """:func:`learch.core.world.step`; a world without agents (``agents == ()``) is one
        whose agents the tables know (robot-independent): only its robot, tick, waypoint index
        and collisions move on."""
        if world.agents or not world.scenario.agents:
            return step(world, command)
        if command not in valid_commands(world):
            raise RuntimeError(f"demonstrator: command {command!r} is not valid")
        tables = self._tables_for(world.scenario)
        tables.agents.extend(world.tick + 1)
        robot = moved(world.robot, command)
        return World(scenario=world.scenario, tick=world.tick + 1, robot=robot,
                     waypoint_index=advance_waypoints(world.scenario, robot, world.waypoint_index),
                     collisions=world.collisions + tables.collisions(world.tick, world.robot, robot),
                     last_command=command)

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
