"""What the robot perceives, as the arrays of the Gymnasium observation (docs/design.md §1-2; paper 3.5).

Three arrays, all read from one :class:`~learch.core.world.World` (the world *now*, not a
candidate's world after a command, as the learner's step features are):

``window``, int8, shape ``(3, 5, 5)``, values in ``[-1, 1]``
    The 5x5 window centred on the robot, channels ``type``, ``dx``, ``dy``. Row ``r`` is
    ``dy = 2 - r`` (row 0 is the top, ``dy = +2``), column ``c`` is ``dx = c - 2``, so the
    window reads like the map. ``type`` is -1 for a static obstacle or an off-map cell (cells
    beyond an open edge, ``Scenario.open_edges``, are free), 0 free, +1 a moving agent;
    ``dx, dy`` are that agent's displayed next move (0, 0 without an agent). The robot's own
    cell (row 2, column 2) is 0 unless an agent stands on it (a collision). These are exactly
    the numbers of the learner's ``window`` feature group (``learch.learn.features``), in the
    same order: ``window.reshape(-1)`` equals it.
``goal``, float32, shape ``(2,)``, values in ``[-1, 1]``
    The offset from the robot to the active waypoint, ``(wx - x) / max(W - 1, 1)`` and
    ``(wy - y) / max(H - 1, 1)``: its signs say where the waypoint lies, its size how far.
    ``(0, 0)`` once the last waypoint is reached.
``approach``, int8, shape ``(len(scenario.commands),)``, values in ``[-1, 1]``
    Per scenario command (in ``scenario.commands`` order, the action order): the sign of the
    change of the geodesic distance to the active waypoint if the robot took it (+1 closer,
    -1 farther, 0 neither), over free cells ignoring moving agents (``learch.core.grid``): the
    geodesic form of the paper's goal feature (docs/design.md §2), for every command at once. ``stop``,
    invalid commands and a finished episode give 0.

The window is computed here from the world rather than through the learner's
:class:`~learch.learn.features.Featurizer`, so the environment depends on the world model and
not on the learner (and does not change when a feature set does); a test checks they agree.
"""

from __future__ import annotations

import numpy as np

from learch.core.grid import padded_static
from learch.core.scenario import Scenario
from learch.core.world import DELTAS, World
from learch.gym.tables import WINDOW_RADIUS, WINDOW_SIZE, CellTables

WINDOW_CHANNELS = ("type", "dx", "dy")
"""The window's channels, in order."""


class Observer:
    """The observation arrays of one scenario's worlds.

    Holds only what follows from the scenario (the padded static map, the ``goal`` and
    ``approach`` of every cell, :class:`~learch.gym.tables.CellTables`); immutable after
    construction. The window is computed from the world's agents here; the fast path of
    :class:`~learch.gym.env.LearchNavEnv` reads it from a precomputed picture instead, and
    a test checks the two agree.
    """

    def __init__(self, scenario: Scenario, cells: CellTables | None = None):
        self.scenario = scenario
        self.cells = CellTables(scenario) if cells is None else cells
        self._static = padded_static(scenario, WINDOW_RADIUS)

    def observe(self, world: World) -> dict[str, np.ndarray]:
        """The observation of ``world``: fresh arrays keyed ``window``, ``goal``, ``approach``."""
        return {
            "window": self.window(world),
            "goal": self.goal(world),
            "approach": self.approach(world),
        }

    def window(self, world: World) -> np.ndarray:
        """The ``(3, 5, 5)`` int8 window (module docstring)."""
        rx, ry = world.robot
        # Padded rows ry .. ry + 2R are dy = -R .. +R; flip them so row 0 is the top (dy = +R).
        types = self._static[ry:ry + WINDOW_SIZE, rx:rx + WINDOW_SIZE][::-1].copy()
        out = np.zeros((len(WINDOW_CHANNELS), WINDOW_SIZE, WINDOW_SIZE), dtype=np.int8)
        out[0] = types
        for agent in world.agents:
            ox, oy = agent.position[0] - rx, agent.position[1] - ry
            if abs(ox) > WINDOW_RADIUS or abs(oy) > WINDOW_RADIUS:
                continue
            row, col = WINDOW_RADIUS - oy, WINDOW_RADIUS + ox
            if out[0, row, col] == 1:
                continue  # two agents on one cell: the first in scenario order is seen
            out[0, row, col] = 1
            out[1, row, col], out[2, row, col] = DELTAS[agent.next_move]
        return out

    def goal(self, world: World) -> np.ndarray:
        """The ``(2,)`` float32 offset to the active waypoint, scaled into ``[-1, 1]``."""
        return self.cells.goal[world.waypoint_index, self._cell(world)].copy()

    def approach(self, world: World) -> np.ndarray:
        """Per command, the sign of the change of geodesic distance it would bring."""
        return self.cells.approach[world.waypoint_index, self._cell(world)].copy()

    def _cell(self, world: World) -> int:
        return world.robot[1] * self.cells.width + world.robot[0]


__all__ = ["WINDOW_CHANNELS", "WINDOW_RADIUS", "WINDOW_SIZE", "Observer"]
