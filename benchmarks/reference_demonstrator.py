"""The demonstrator as it was before the forward search: the reference ``learch-nav bench
--scale`` times the demonstrator against, in the same run.

On scenarios whose agents do not depend on the robot it reads every plan off the space-time
table (:mod:`learch.expert.spacetime`), also on big worlds (a window of ticks from the world
asked about, :meth:`learch.expert.tables.ScenarioTables.table_for`); it learns the agents'
cells by stepping a whole world (:func:`learch.core.world.step`) per tick, and a demonstration
steps whole worlds too. Its plans are the same (tests/test_demonstrator_plans.py); only the time
differs. What the current demonstrator still shares with it (the table, the styles, A* over
worlds, noise) is imported, not copied.
"""

from __future__ import annotations

from learch.core.world import World, step
from learch.expert.demonstrator import Demonstrator
from learch.expert.spacetime import AgentTracks
from learch.expert.tables import ScenarioTables


class SteppedTracks(AgentTracks):
    """The agents' cells learnt by stepping a whole world with the robot standing still."""

    def _next_positions(self, tick: int, before: tuple) -> tuple:
        self._world = step(self._world, "stop")
        return tuple(a.position for a in self._world.agents)


class ReferenceDemonstrator(Demonstrator):
    """The previous demonstrator (see the module docstring)."""

    def _tables_for(self, scenario) -> ScenarioTables:
        tables = self._tables.get(scenario)
        if tables is None:
            tables = super()._tables_for(scenario)
            if tables.independent:
                tables.agents = SteppedTracks(scenario, tables.costs, tables.free)
        return tables

    def _reads_table(self, tables: ScenarioTables) -> bool:
        return tables.independent

    def _robot_only(self, world: World) -> World:
        return world

    def _advance(self, world: World, command: str) -> World:
        return step(world, command)

    def with_noise(self, noise: float) -> "ReferenceDemonstrator":
        other = ReferenceDemonstrator(self.style, noise)
        other._tables = self._tables
        return other
