"""The groups of step features, one class each, in one registry (docs/design.md §2; paper 3.1, 3.5).

A group is a named block of phi (the list of groups and their meaning is in
:mod:`learch.learn.features`). Each :class:`FeatureGroup` subclass holds, for one scenario:
its dimension names (:meth:`~FeatureGroup.names`), its reference part read from a pair of
worlds (:meth:`~FeatureGroup.reference`), and its vectorised part for many steps at once
(:meth:`~FeatureGroup.vectorised`, from numpy :class:`AgentLayer` grids). Registering a new
group is one class with :func:`register`; :data:`FEATURE_GROUPS` lists them by name.

Commands are :data:`learch.core.world.COMMANDS` indices, with
:data:`learch.learn.command_index.NO_COMMAND` for "no previous command" (see
:mod:`learch.learn.command_index`).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import ClassVar, Sequence

import numpy as np

from learch.core.grid import geodesic_distances, padded_static
from learch.core.world import COMMANDS, DELTAS, Agent, World
from learch.learn.command_index import INDEX, NO_COMMAND, STOP, index_of

RAY_RANGE = 10
"""Rays look this many cells far; the distance when nothing is in range (paper 3.1)."""
WINDOW_RADIUS = 2
"""The window is ``(2 * WINDOW_RADIUS + 1)`` cells square: 5x5 (paper 3.5)."""
PAD = RAY_RANGE
"""Padding of the layer grids: enough for rays and the window."""
_RAY_DIRECTIONS = ((-1, 0), (0, 1), (1, 0))  # left, ahead, right
_RAY_NAMES = ("left", "ahead", "right")
_WINDOW_OFFSETS = tuple(
    (dx, dy)
    for dy in range(WINDOW_RADIUS, -WINDOW_RADIUS - 1, -1)
    for dx in range(-WINDOW_RADIUS, WINDOW_RADIUS + 1)
)


# --------------------------------------------------------------------------------------------
# What the groups read


@dataclasses.dataclass(frozen=True, eq=False)
class AgentLayer:
    """The moving agents of one world as grids padded by :data:`PAD` cells, indexed [y, x]."""

    types: np.ndarray
    """int8, (H + 2 PAD, W + 2 PAD): -1 obstacle or closed off-map, 0 free, +1 agent."""
    dx: np.ndarray
    """int8, same shape: the x step of the agent's displayed next move (0 without agent)."""
    dy: np.ndarray
    tables: dict
    """Group name -> a per-layer table a group precomputes (:meth:`FeatureGroup.layer_table`)."""
    count: np.ndarray | None = None
    """int8, same shape: how many agents stand on each cell (all of them, not only the first)."""
    arrivals: np.ndarray | None = None
    """int8 (len(COMMANDS), H + 2 PAD, W + 2 PAD): ``arrivals[c, y, x]`` agents moved into
    ``(x, y)`` from the neighbour ``(x, y) + DELTAS[COMMANDS[c]]`` during the tick that led to
    this layer (the ``stop`` row is 0); ``None`` for a layer built without the agents before
    (:meth:`learch.learn.features.Featurizer.layer`). Collisions are read from it
    (:mod:`learch.learn.collision`)."""


@dataclasses.dataclass(frozen=True, eq=False)
class Steps:
    """``E`` steps for the vectorised features; commands are COMMANDS indices."""

    layers: Sequence[AgentLayer]
    layer_index: np.ndarray
    """(E,): the agents of step ``e``'s world after are ``layers[layer_index[e]]``."""
    robot_before: np.ndarray
    """(E, 2) cells (x, y) before the step."""
    robot_after: np.ndarray
    command: np.ndarray
    """(E,) COMMANDS indices of the steps' commands."""
    waypoint_before: np.ndarray
    """(E,) ``World.waypoint_index`` before the step."""
    waypoint_after: np.ndarray
    previous_command: np.ndarray | None = None
    """(E,) COMMANDS indices of the previous commands (NO_COMMAND for none), for path groups;
    ``None``: path groups give 0 (the fast search scores them per path)."""


class Perception:
    """What follows from the scenario alone: the padded static grid and what a cell holds."""

    def __init__(self, scenario):
        self.scenario = scenario
        self.static = padded_static(scenario, PAD)
        """int8 (H + 2 PAD, W + 2 PAD): -1 for obstacles and closed off-map cells, 0 otherwise
        (:func:`learch.core.grid.padded_static`)."""

    def agent_speed(self, agent: Agent) -> float:
        """The speed the rays report: ``1/period`` for ``ahead``, else 1 moving, 0 staying."""
        motion = self.scenario.agents[agent.index].motion
        if motion.kind == "ahead":
            return float(np.float32(1.0 / motion.period))
        return 0.0 if agent.next_move == "stop" else 1.0

    def object_at(self, world: World, cell, speed: bool = True) -> tuple[int, float]:
        """(type, speed) of what ``cell`` holds as perception sees it (speed only if asked)."""
        s = self.scenario
        x, y = cell
        if not s.in_bounds(cell):
            return int(self.static[y + PAD, x + PAD]), 0.0
        if s.obstacles[y, x]:
            return -1, 0.0
        agent = world.agent_at(cell)
        if agent is not None:
            return 1, self.agent_speed(agent) if speed else 0.0
        return 0, 0.0


# --------------------------------------------------------------------------------------------
# The groups


class FeatureGroup:
    """One named block of phi on one scenario: names, reference part, vectorised part."""

    name: ClassVar[str]
    integral: ClassVar[bool] = True
    """All its values are integers (caches may then be int8)."""
    path: ClassVar[bool] = False
    """It depends on the previous step's command (a :class:`PathGroup`): the fast search
    scores it per path."""

    def __init__(self, perception: Perception):
        self.perception = perception
        self.scenario = perception.scenario

    @classmethod
    def names(cls, scenario) -> list[str]:
        """One name per dimension, in order."""
        raise NotImplementedError

    def reference(self, before: World, command: str, after: World) -> list[float]:
        """The group's values for one step, read straight from the worlds."""
        raise NotImplementedError

    def vectorised(self, steps: Steps) -> np.ndarray:
        """The group's values for many steps, (E, len(names)); equal to :meth:`reference`."""
        raise NotImplementedError

    def layer_table(self, types: np.ndarray, agents: Sequence[Agent]) -> np.ndarray | None:
        """A table to precompute per agent layer (``AgentLayer.tables[name]``), or None."""
        return None


class PathGroup(FeatureGroup):
    """A *path* group: its values depend on the step's command and the previous step's
    (``world_before.last_command``), nothing else, so within a sequence they follow the
    candidate's path rather than the step's state. A subclass gives :meth:`path_table`; its
    reference and vectorised parts read that table, and the fast search scores the group per
    candidate path from the same table (:class:`learch.learn.features.PathFeatures`)."""

    path = True

    @classmethod
    def path_table(cls) -> np.ndarray:
        """(NO_COMMAND + 1, len(COMMANDS), len(names)): ``table[p, c]`` is the group's values
        for command ``c`` after previous command ``p`` (COMMANDS indices; NO_COMMAND: none).
        The same on every scenario: one training set spans scenarios."""
        raise NotImplementedError

    def reference(self, before, command, after) -> list[float]:
        return [float(v) for v in self.path_table()[index_of(before.last_command), INDEX[command]]]

    def vectorised(self, steps: Steps) -> np.ndarray:
        table = self.path_table()
        if steps.previous_command is None:  # the fast search fills these dimensions per path
            return np.zeros((len(steps.command), table.shape[2]), dtype=table.dtype)
        return table[np.asarray(steps.previous_command, dtype=np.intp),
                     np.asarray(steps.command, dtype=np.intp)]


FEATURE_GROUPS: dict[str, type[FeatureGroup]] = {}
"""Every feature group by name, in registration order."""


def register(cls: type[FeatureGroup]) -> type[FeatureGroup]:
    """Class decorator: add a group to :data:`FEATURE_GROUPS` (a feature set names its groups
    joined by ``+``, so a group's name holds no ``+``)."""
    if not cls.name or "+" in cls.name:
        raise ValueError(f"feature group name {cls.name!r}: expected a non-empty name without '+'")
    if cls.name in FEATURE_GROUPS:
        raise ValueError(f"feature group {cls.name!r} is registered twice")
    FEATURE_GROUPS[cls.name] = cls
    return cls


@register
class Rays(FeatureGroup):
    """Distance, type and speed of the nearest object left, ahead and right (paper 3.1)."""

    name = "rays"
    integral = False  # speeds 1/period

    @classmethod
    def names(cls, scenario) -> list[str]:
        return [f"rays.{ray}.{part}" for ray in _RAY_NAMES for part in ("distance", "type", "speed")]

    def reference(self, before, command, after) -> list[float]:
        values: list[float] = []
        rx, ry = after.robot
        for dx, dy in _RAY_DIRECTIONS:
            found = (float(RAY_RANGE), 0.0, 0.0)
            for k in range(1, RAY_RANGE + 1):
                kind, speed = self.perception.object_at(after, (rx + k * dx, ry + k * dy))
                if kind != 0:
                    found = (float(k), float(kind), speed)
                    break
            values += found
        return values

    def vectorised(self, steps: Steps) -> np.ndarray:
        tables = np.stack([layer.tables[self.name] for layer in steps.layers])
        ax = steps.robot_after[:, 0].astype(np.intp)
        ay = steps.robot_after[:, 1].astype(np.intp)
        return tables[steps.layer_index, ay, ax]

    def layer_table(self, types, agents) -> np.ndarray:
        """The rays for a robot on every map cell: (H, W, 9), float32."""
        speed = np.zeros(types.shape, dtype=np.float32)
        for agent in reversed(agents):  # a shared cell: the first agent's speed (``agent_at``)
            speed[agent.position[1] + PAD, agent.position[0] + PAD] = self.perception.agent_speed(agent)
        height, width = self.scenario.height, self.scenario.width
        table = np.zeros((height, width, 9), dtype=np.float32)
        for r, (dx, dy) in enumerate(_RAY_DIRECTIONS):
            dist = np.full((height, width), float(RAY_RANGE), dtype=np.float32)
            kind = np.zeros((height, width), dtype=np.float32)
            spd = np.zeros((height, width), dtype=np.float32)
            for k in range(RAY_RANGE, 0, -1):  # far to near: the nearest object wins
                ys = slice(PAD + k * dy, PAD + k * dy + height)
                xs = slice(PAD + k * dx, PAD + k * dx + width)
                here = types[ys, xs]
                hit = here != 0
                dist[hit] = k
                kind[hit] = here[hit]
                spd[hit] = speed[ys, xs][hit]
            table[:, :, 3 * r] = dist
            table[:, :, 3 * r + 1] = kind
            table[:, :, 3 * r + 2] = spd
        return table


@register
class Window(FeatureGroup):
    """The 5x5 window around the robot: 25 types, then 25 ``dx`` and 25 ``dy`` (paper 3.5)."""

    name = "window"

    @classmethod
    def names(cls, scenario) -> list[str]:
        cells = [f"{dx:+d},{dy:+d}" for dx, dy in _WINDOW_OFFSETS]
        return ([f"window.type[{c}]" for c in cells] + [f"window.dx[{c}]" for c in cells]
                + [f"window.dy[{c}]" for c in cells])

    def reference(self, before, command, after) -> list[float]:
        types, dxs, dys = [], [], []
        rx, ry = after.robot
        for ox, oy in _WINDOW_OFFSETS:
            cell = (rx + ox, ry + oy)
            kind, _ = self.perception.object_at(after, cell, speed=False)
            agent = after.agent_at(cell) if kind == 1 else None
            types.append(float(kind))
            mx, my = DELTAS[agent.next_move] if agent is not None else (0, 0)
            dxs.append(float(mx))
            dys.append(float(my))
        return types + dxs + dys

    @staticmethod
    def _grids(layer: AgentLayer) -> np.ndarray:
        """int8 (3, H, W): the layer's types, dx and dy, stacked once per layer (kept in its
        ``tables``, which the layer cache shares between calls)."""
        grids = layer.tables.get("window.grids")
        if grids is None:
            grids = layer.tables["window.grids"] = np.stack([layer.types, layer.dx, layer.dy]).astype(np.int8)
        return grids

    def vectorised(self, steps: Steps) -> np.ndarray:
        # One gather from the layers' three grids, flattened: (layer, 3, y, x) -> (E, 3, cells).
        height, width = steps.layers[0].types.shape
        grids = np.stack([self._grids(layer) for layer in steps.layers])
        after = steps.robot_after.astype(np.intp)
        base = (np.asarray(steps.layer_index, dtype=np.intp) * (3 * height) + after[:, 1] + PAD) * width \
            + after[:, 0] + PAD
        flat = base[:, None] + _window_lanes(height, width)[None, :]
        return grids.reshape(-1)[flat]


@functools.lru_cache(maxsize=64)
def _window_lanes(height: int, width: int) -> np.ndarray:
    """Flat offsets of the window's cells in a (3, H, W) block: types, then dx, then dy."""
    offsets = np.asarray(_WINDOW_OFFSETS, dtype=np.intp)
    cells = offsets[:, 1] * width + offsets[:, 0]
    return np.concatenate([cells + g * height * width for g in range(3)])


@register
class Control(FeatureGroup):
    """One-hot over the scenario's commands in -1/+1 form (its columns: ``scenario.commands``)."""

    name = "control"

    def __init__(self, perception: Perception):
        super().__init__(perception)
        self._column = np.zeros(len(COMMANDS), dtype=np.intp)
        """COMMANDS index -> its column (its place in ``scenario.commands``)."""
        for column, command in enumerate(self.scenario.commands):
            self._column[INDEX[command]] = column

    @classmethod
    def names(cls, scenario) -> list[str]:
        return [f"control.{command}" for command in scenario.commands]

    def reference(self, before, command, after) -> list[float]:
        return [1.0 if c == command else -1.0 for c in self.scenario.commands]

    def vectorised(self, steps: Steps) -> np.ndarray:
        n = len(steps.command)
        block = np.full((n, len(self.scenario.commands)), -1, dtype=np.int8)
        block[np.arange(n), self._column[np.asarray(steps.command, dtype=np.intp)]] = 1
        return block


@register
class Goal(FeatureGroup):
    """Sign of the change of Manhattan distance to the active waypoint, and a reached bit."""

    name = "goal"
    geodesic: ClassVar[bool] = False

    @classmethod
    def names(cls, scenario) -> list[str]:
        return [f"{cls.name}.approach", f"{cls.name}.reached"]

    def _distance_maps(self) -> np.ndarray:
        """(waypoints, H, W) BFS distances (geodesic groups only)."""
        maps = self.__dict__.get("_maps")
        if maps is None:
            maps = np.stack([geodesic_distances(self.scenario, w) for w in self.scenario.waypoints])
            self._maps = maps
        return maps

    def reference(self, before, command, after) -> list[float]:
        reached = 1.0 if after.waypoint_index > before.waypoint_index else 0.0
        goal = before.active_waypoint
        if goal is None:
            return [0.0, reached]
        if self.geodesic:
            dist = self._distance_maps()[before.waypoint_index]
            d0 = dist[before.robot[1], before.robot[0]]
            d1 = dist[after.robot[1], after.robot[0]]
        else:
            d0 = abs(before.robot[0] - goal[0]) + abs(before.robot[1] - goal[1])
            d1 = abs(after.robot[0] - goal[0]) + abs(after.robot[1] - goal[1])
        return [float(np.sign(int(d0) - int(d1))), reached]

    def vectorised(self, steps: Steps) -> np.ndarray:
        waypoint_before, waypoint_after = steps.waypoint_before, steps.waypoint_after
        count = len(self.scenario.waypoints)
        reached = (waypoint_after > waypoint_before).astype(np.int64)
        active = waypoint_before < count
        wp = np.minimum(waypoint_before, count - 1).astype(np.intp)
        bx, by = steps.robot_before[:, 0].astype(np.intp), steps.robot_before[:, 1].astype(np.intp)
        ax, ay = steps.robot_after[:, 0].astype(np.intp), steps.robot_after[:, 1].astype(np.intp)
        if self.geodesic:
            maps = self._distance_maps()
            d0 = maps[wp, by, bx]
            d1 = maps[wp, ay, ax]
        else:
            goals = np.asarray(self.scenario.waypoints, dtype=np.int64)[wp]
            d0 = np.abs(bx - goals[:, 0]) + np.abs(by - goals[:, 1])
            d1 = np.abs(ax - goals[:, 0]) + np.abs(ay - goals[:, 1])
        sign = np.where(active, np.sign(d0 - d1), 0)
        return np.stack([sign, reached], axis=1)


@register
class GoalGeodesic(Goal):
    """The ``goal`` group with the BFS distance over static obstacles."""

    name = "goal-geodesic"
    geodesic = True

    def __init__(self, perception: Perception):
        super().__init__(perception)
        self._distance_maps()  # computed once per featurizer, before any step


def _turn_table() -> np.ndarray:
    """``table[previous, command]``: the ``turn`` group, previous in ``0..NO_COMMAND``."""
    table = np.empty((NO_COMMAND + 1, len(COMMANDS), 2), dtype=np.int8)
    for p in range(NO_COMMAND + 1):
        previous_stops = p in (STOP, NO_COMMAND)  # no previous command: standing at the start
        for c in range(len(COMMANDS)):
            stops = c == STOP
            change = not previous_stops and not stops and p != c
            table[p, c] = (1 if change else -1, 1 if previous_stops != stops else -1)
    return table


TURN_TABLE = _turn_table()


@register
class Turn(PathGroup):
    """Change of moving direction and start/stop against the previous command (a path group)."""

    name = "turn"

    @classmethod
    def names(cls, scenario) -> list[str]:
        return ["turn.change", "turn.startstop"]

    @classmethod
    def path_table(cls) -> np.ndarray:
        return TURN_TABLE


@register
class Done(FeatureGroup):
    """1 when the world before is done (a padding step; the featurizer sets it)."""

    name = "done"

    @classmethod
    def names(cls, scenario) -> list[str]:
        return ["done"]

    def reference(self, before, command, after) -> list[float]:
        return [0.0]  # a done step is one constant vector, written by the featurizer

    def vectorised(self, steps: Steps) -> np.ndarray:
        return np.zeros((len(steps.command), 1), dtype=np.int8)


__all__ = [
    "FEATURE_GROUPS", "PAD", "RAY_RANGE", "TURN_TABLE", "WINDOW_RADIUS", "AgentLayer",
    "FeatureGroup", "PathGroup", "Perception", "Steps", "register",
]
