"""What the robot perceives, as the arrays of the Gymnasium observation (DESIGN §1-2; paper 3.5).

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
    geodesic form of the paper's goal feature (DESIGN §2), for every command at once. ``stop``,
    invalid commands and a finished episode give 0.

The window is computed here from the world rather than through the learner's
:class:`~learch.learn.features.Featurizer`, so the environment depends on the world model and
not on the learner (and does not change when a feature set does); a test checks they agree.
"""

from __future__ import annotations

import numpy as np

from learch.core.grid import geodesic_distances
from learch.core.scenario import Scenario
from learch.core.world import DELTAS, World, moved

WINDOW_RADIUS = 2
WINDOW_SIZE = 2 * WINDOW_RADIUS + 1
WINDOW_CHANNELS = ("type", "dx", "dy")
"""The window's channels, in order."""


class Perception:
    """The observation arrays of one scenario's worlds.

    Holds only what follows from the scenario (the padded static map, one BFS distance map per
    waypoint); immutable after construction.
    """

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self._static = _padded_static(scenario, WINDOW_RADIUS)
        self._distances = [geodesic_distances(scenario, w) for w in scenario.waypoints]
        self._scale = (max(scenario.width - 1, 1), max(scenario.height - 1, 1))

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
        target = world.active_waypoint
        if target is None:
            return np.zeros(2, dtype=np.float32)
        return np.array(
            [(target[0] - world.robot[0]) / self._scale[0],
             (target[1] - world.robot[1]) / self._scale[1]],
            dtype=np.float32,
        )

    def approach(self, world: World) -> np.ndarray:
        """Per command, the sign of the change of geodesic distance it would bring."""
        scenario = self.scenario
        out = np.zeros(len(scenario.commands), dtype=np.int8)
        if world.done:
            return out
        distances = self._distances[world.waypoint_index]
        here = int(distances[world.robot[1], world.robot[0]])
        for i, command in enumerate(scenario.commands):
            target = moved(world.robot, command)
            if command != "stop" and scenario.is_free(target):
                out[i] = np.sign(here - int(distances[target[1], target[0]]))
        return out


def _padded_static(scenario: Scenario, pad: int) -> np.ndarray:
    """int8 ``(H + 2 pad, W + 2 pad)`` indexed ``[y + pad, x + pad]``: -1 for static obstacles
    and for off-map cells beyond closed edges, 0 otherwise."""
    height, width = scenario.height, scenario.width
    ys = np.arange(-pad, height + pad)[:, None]
    xs = np.arange(-pad, width + pad)[None, :]
    closed = np.zeros((height + 2 * pad, width + 2 * pad), dtype=bool)
    for edge, beyond in (("left", xs < 0), ("right", xs >= width),
                         ("bottom", ys < 0), ("top", ys >= height)):
        if edge not in scenario.open_edges:
            closed |= np.broadcast_to(beyond, closed.shape)
    grid = np.where(closed, -1, 0).astype(np.int8)
    grid[pad:pad + height, pad:pad + width] = np.where(scenario.obstacles, -1, 0)
    return grid


__all__ = ["WINDOW_CHANNELS", "WINDOW_RADIUS", "WINDOW_SIZE", "Perception"]
