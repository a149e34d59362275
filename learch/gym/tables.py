"""Lookup tables behind the fast environments (docs/gym.md, "Speed").

Everything a step needs that does not depend on the robot is computed once per scenario:

:class:`CellTables`
    Per robot cell ``c = y * W + x``: the cell each action leads to, the action mask, and per
    active waypoint the ``goal`` and ``approach`` observations (:mod:`learch.gym.perception`).
:class:`AgentTimeline`
    When no agent's motion depends on the robot (:func:`learch.core.world.agents_depend_on_robot`
    is ``False``: scripted agents and ``ahead`` agents that do not yield), the agents at every
    tick ``0 .. horizon`` are fixed by the scenario. They are read off one
    :func:`learch.core.world.rollout` of the world model (the robot standing still: it does
    not matter), so the tables hold the world model's own agents. From them: the window's
    picture of the agents at every tick and the collisions of every move at every tick.

A scenario whose agents yield to the robot has no timeline: its environments step
:func:`learch.core.world.step` (the slower, reference path).
"""

from __future__ import annotations

import numpy as np

from learch.core.grid import geodesic_distances, padded_static
from learch.core.scenario import Scenario
from learch.core.world import (
    DELTAS, World, agents_depend_on_robot, initial_world, moved, rollout, valid_commands,
)

WINDOW_RADIUS = 2
WINDOW_SIZE = 2 * WINDOW_RADIUS + 1
WINDOWS_BYTES = 32 * 2 ** 20
"""The largest table of every (tick, cell)'s window (:attr:`AgentTimeline.windows`) kept;
beyond it, each step cuts the window out of the timeline's picture (slower, the same values)."""
TIMELINE_BYTES = 64 * 2 ** 20
"""The largest :class:`AgentTimeline` a fast environment keeps; a scenario whose timeline would
be larger (a huge map with a long horizon) takes the reference path."""


class CellTables:
    """Per robot cell, what follows from the scenario alone (module docstring)."""

    def __init__(self, scenario: Scenario):
        height, width = scenario.height, scenario.width
        commands = scenario.commands
        n_cells, n_actions = height * width, len(commands)
        self.width = width
        self.stop = commands.index("stop")
        self.xy: list[tuple[int, int]] = [(c % width, c // width) for c in range(n_cells)]
        """The ``(x, y)`` of each cell."""
        self.valid = np.zeros((n_cells, n_actions), dtype=np.int8)
        """int8 ``(cells, actions)``: 1 where the command is valid (``valid_commands``)."""
        self.next_cell = np.tile(np.arange(n_cells)[:, None], (1, n_actions))
        """``(cells, actions)``: the cell each valid action leads to (the cell itself else)."""
        for c, xy in enumerate(self.xy):
            valid = valid_commands(World(scenario=scenario, robot=xy))
            for i, command in enumerate(commands):
                if command in valid:
                    tx, ty = moved(xy, command)
                    self.valid[c, i] = 1
                    self.next_cell[c, i] = ty * width + tx
        self.done_mask = np.zeros(n_actions, dtype=np.int8)
        """The mask once the last waypoint is reached: only ``stop``."""
        self.done_mask[self.stop] = 1
        self.waypoint_cell = [y * width + x for x, y in scenario.waypoints] + [-1]
        """The cell of waypoint ``i``; ``-1`` past the last (no cell reaches it)."""
        self.goal, self.approach = _goal_and_approach(scenario, self)
        self.masks = np.concatenate([self.valid, self.done_mask[None, :]])
        """``(cells + 1, actions)``: the mask in cell ``c`` at row ``c``, once done at the last."""
        self.valid_rows: list[list[int]] = self.valid.tolist()
        self.next_rows: list[list[int]] = self.next_cell.tolist()
        for array in (self.valid, self.next_cell, self.done_mask, self.goal, self.approach,
                      self.masks):
            array.flags.writeable = False  # shared by every environment of the scenario


def _goal_and_approach(scenario: Scenario, cells: CellTables) -> tuple[np.ndarray, np.ndarray]:
    """float32 ``(K + 1, cells, 2)`` and int8 ``(K + 1, cells, actions)``; row ``K`` (every
    waypoint reached) is zero."""
    n_cells, n_actions = cells.valid.shape
    count = len(scenario.waypoints)
    xs = np.array([xy[0] for xy in cells.xy])
    ys = np.array([xy[1] for xy in cells.xy])
    scale = (max(scenario.width - 1, 1), max(scenario.height - 1, 1))
    goal = np.zeros((count + 1, n_cells, 2), dtype=np.float32)
    approach = np.zeros((count + 1, n_cells, n_actions), dtype=np.int8)
    for index, (wx, wy) in enumerate(scenario.waypoints):
        goal[index, :, 0] = (wx - xs) / scale[0]
        goal[index, :, 1] = (wy - ys) / scale[1]
        here = geodesic_distances(scenario, (wx, wy)).reshape(-1)
        for i, command in enumerate(scenario.commands):
            if command != "stop":
                change = np.sign(here - here[cells.next_cell[:, i]])
                approach[index, :, i] = np.where(cells.valid[:, i] == 1, change, 0)
    return goal, approach


class AgentTimeline:
    """The agents at every tick of a scenario whose agents ignore the robot (module docstring).

    ``scene[t]`` is the window's three channels over the padded map at tick ``t``, rows
    flipped so that the robot at ``(x, y)`` sees ``scene[t, :, H-1-y : H-1-y+5, x : x+5]``
    (:attr:`corner`). ``hits[t, c, a]`` is the number of agents the robot collides with from
    tick ``t`` to ``t + 1`` when it takes the valid action ``a`` in cell ``c`` (docs/design.md §1:
    the agents ending the tick in its new cell, and those swapping cells with it).
    """

    def __init__(self, scenario: Scenario, cells: CellTables):
        if agents_depend_on_robot(scenario):
            raise ValueError(f"{scenario.source}: agents yield to the robot: no fixed timeline")
        worlds = rollout(initial_world(scenario), ["stop"] * scenario.horizon)
        self.agents = [world.agents for world in worlds]
        """The agents (with their displayed moves) at every tick: the world model's own."""
        width = scenario.width
        self.positions = np.array(
            [[a.position[1] * width + a.position[0] for a in agents] for agents in self.agents],
            dtype=np.int64).reshape(len(worlds), len(scenario.agents))
        """``(ticks, agents)``: every agent's cell at every tick."""
        self.corner = [(scenario.height - 1 - y, x) for x, y in cells.xy]
        self.scene = _scene(scenario, self.agents)
        self.hits = _hits(self.positions, cells)
        self.window_index = _window_index(self.scene.shape, self.corner)
        """``(cells, 75)``: where each cell's window lies in one tick's flattened scene."""
        self.windows = None
        """``(ticks * cells, 3, 5, 5)``: the window of tick ``t`` in cell ``c`` at row
        ``t * cells + c``, when it fits in :data:`WINDOWS_BYTES` (else ``None``: read the
        scene)."""
        if self.scene.shape[0] * self.window_index.size <= WINDOWS_BYTES:
            flat = self.scene.reshape(len(self.scene), -1)
            self.windows = flat[:, self.window_index].reshape(-1, 3, WINDOW_SIZE, WINDOW_SIZE)
        for array in (self.positions, self.scene, self.hits, self.windows):
            if array is not None:
                array.flags.writeable = False  # shared by every environment of the scenario


def _window_index(shape: tuple[int, ...], corner: list[tuple[int, int]]) -> np.ndarray:
    _, channels, rows, cols = shape
    offsets = (np.arange(channels)[:, None, None] * rows * cols
               + np.arange(WINDOW_SIZE)[None, :, None] * cols
               + np.arange(WINDOW_SIZE)[None, None, :]).reshape(-1)
    return np.array([r * cols + c for r, c in corner], dtype=np.int64)[:, None] + offsets


def _hits(positions: np.ndarray, cells: CellTables) -> np.ndarray:
    """int8 ``(ticks - 1, cells, actions)``: :attr:`AgentTimeline.hits`."""
    n_cells, n_actions = cells.next_cell.shape
    ticks = len(positions) - 1
    steps = np.arange(ticks)
    arriving = np.zeros((ticks, n_cells), dtype=np.int8)
    for new in positions[1:].T:  # one agent at a time
        np.add.at(arriving, (steps, new), 1)
    hits = arriving[:, cells.next_cell]  # ending the tick in the robot's new cell
    for old, new in zip(positions[:-1].T, positions[1:].T):
        # Swapping: the agent goes from the robot's new cell to the robot's old cell.
        for a in range(n_actions):
            swapping = (old != new) & (cells.next_cell[new, a] == old)
            np.add.at(hits, (steps[swapping], new[swapping], a), 1)
    return hits


def timeline_bytes(scenario: Scenario) -> int:
    """The size of a scenario's :class:`AgentTimeline` arrays (the scene and the hits)."""
    pad = 2 * WINDOW_RADIUS
    cells = scenario.height * scenario.width
    return (scenario.horizon + 1) * 3 * (scenario.height + pad) * (scenario.width + pad) + (
        scenario.horizon * cells * len(scenario.commands))


def tabulable(scenario: Scenario) -> bool:
    """Whether the scenario has a timeline: no agent yields, its arrays are not too big."""
    return not agents_depend_on_robot(scenario) and timeline_bytes(scenario) <= TIMELINE_BYTES


def timeline_for(scenario: Scenario, cells: CellTables) -> AgentTimeline | None:
    """The scenario's timeline, or ``None`` when it is not :func:`tabulable`."""
    return AgentTimeline(scenario, cells) if tabulable(scenario) else None


def tables_for(scenario: Scenario) -> tuple[CellTables, AgentTimeline | None]:
    """The scenario's tables, shared by every environment of a scenario with the same map,
    waypoints, agents, commands and horizon (so that 1,000 copies hold one set)."""
    key = (scenario.obstacles.shape, scenario.obstacles.tobytes(), scenario.waypoints,
           scenario.agents, scenario.commands, scenario.open_edges, scenario.horizon)
    tables = _TABLES.get(key)
    if tables is None:
        cells = CellTables(scenario)
        tables = _TABLES[key] = (cells, timeline_for(scenario, cells))
        while len(_TABLES) > _TABLES_KEPT:
            _TABLES.pop(next(iter(_TABLES)))
    return tables


_TABLES: dict[tuple, tuple[CellTables, AgentTimeline | None]] = {}
_TABLES_KEPT = 8


def _scene(scenario: Scenario, agents_by_tick: list) -> np.ndarray:
    """int8 ``(ticks, 3, H + 4, W + 4)``: the window's channels at every tick, rows flipped."""
    static = padded_static(scenario, WINDOW_RADIUS)[::-1]
    ticks = len(agents_by_tick)
    scene = np.zeros((ticks, 3) + static.shape, dtype=np.int8)
    scene[:, 0] = static
    top = scenario.height - 1 + WINDOW_RADIUS
    for t, agents in enumerate(agents_by_tick):
        types, dxs, dys = scene[t]
        for agent in agents:
            row, col = top - agent.position[1], agent.position[0] + WINDOW_RADIUS
            if types[row, col] == 1:
                continue  # two agents on one cell: the first in scenario order is seen
            types[row, col] = 1
            dxs[row, col], dys[row, col] = DELTAS[agent.next_move]
    return scene


__all__ = ["TIMELINE_BYTES", "WINDOWS_BYTES", "AgentTimeline", "CellTables",
           "tables_for", "tabulable", "timeline_bytes", "timeline_for"]
