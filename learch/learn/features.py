"""Step features phi(world_before, command, world_after) (DESIGN §2; paper 3.1 and 3.5).

A candidate command is scored on the world *after* it is executed. A feature vector is the
concatenation of groups, in the order the feature set names them:

``rays`` (9 numbers, the 3x8 world's perception, paper 3.1)
    For the rays left (-x), ahead (+y; the goal direction is always the front there) and right
    (+x) of the robot, in that order: the distance to the nearest object along the ray (1 for
    the adjacent cell; 10 when nothing lies within 10 cells), its type (-1 static obstacle or
    closed map edge, 0 nothing, +1 moving agent) and its speed (0 for nothing and obstacles; for
    an ``ahead`` agent ``1/period``; for any other agent 1 when its displayed next move is a
    move, 0 when it stays). Beyond an open edge (``Scenario.open_edges``) lies clear space.
``window`` (75 numbers, paper 3.5)
    The 5x5 window centred on the robot, cells in reading order (top row ``dy = +2`` first,
    ``dx = -2 .. +2`` within a row): 25 types (-1 obstacle or off-map, 0 free, +1 moving agent),
    then 25 ``dx`` and 25 ``dy`` of the agent's displayed next move (0, 0 without an agent).
    Off-map cells beyond open edges only are free, as for the rays.
``control`` (one per scenario command)
    One-hot over ``scenario.commands`` in -1/+1 form: ``stop`` in the 3x8 world (commands
    up/left/stop/right) is ``(-1, -1, +1, -1)``.
``goal`` (2 numbers)
    The sign of the change of Manhattan distance to the active waypoint of ``world_before``
    (+1 approaching, -1 leaving, 0 neither, 0 when already done) and a reached-a-waypoint bit.
``goal-geodesic`` (2 numbers)
    The same with the BFS distance over static obstacles instead of Manhattan distance.
``turn`` (2 numbers; an extension beyond the paper, which has no feature for it)
    Whether the command changes the robot's motion, in -1/+1 form, against the previous
    command (``world_before.last_command``; at the start, with no previous command, the robot
    counts as standing): ``turn.change`` is +1 when both commands move and differ (a change of
    moving direction; ``up`` after ``up`` is -1, a stop in between is not a turn) and
    ``turn.startstop`` +1 when exactly one of the two is ``stop`` (starting or stopping). It is a
    *path* feature: within a sequence it depends on the previous step's command, not only on
    the step's state, so the fast search scores it per candidate path
    (:attr:`Featurizer.path_dims`, :meth:`Featurizer.turn_codes`).
``done`` (1 number, in every feature set)
    1 when ``world_before`` is already done: a padding step after the last waypoint
    (DESIGN §3, "The episode can end inside the horizon").

**Done steps carry a constant vector.** Once ``world_before`` is done, phi is 0 everywhere
except ``done = 1``, whatever the agents do: every finished step looks alike, so the learner
can give "already finished" one cost per depth and learn that finishing earlier is cheaper
(without it, a multi-step policy next to the last waypoint kept postponing the finish).

:class:`Featurizer` computes phi both ways: :meth:`Featurizer.phi` reads one pair of worlds (the
reference, used by the exhaustive search) and :meth:`Featurizer.edge_features` computes many
steps at once from numpy agent layers (the fast search). Tests check they agree.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from learch.core.grid import geodesic_distances
from learch.core.world import COMMANDS, DELTAS, Agent, World

GROUPS = ("rays", "window", "control", "goal", "goal-geodesic", "turn", "done")
PATH_GROUPS = ("turn",)
"""Groups that depend on the previous step's command (scored per path by the fast search)."""

FEATURE_SETS: dict[str, tuple[str, ...]] = {
    "rays": ("rays", "done"),
    "rays+control": ("rays", "control", "done"),
    "rays+control+goal": ("rays", "control", "goal", "done"),
    "window": ("window", "done"),
    "window+control": ("window", "control", "done"),
    "window+control+goal": ("window", "control", "goal", "done"),
    "window+control+goal-geodesic": ("window", "control", "goal-geodesic", "done"),
    "rays+control+turn": ("rays", "control", "turn", "done"),
    "window+control+goal+turn": ("window", "control", "goal", "turn", "done"),
    "window+control+goal-geodesic+turn": ("window", "control", "goal-geodesic", "turn", "done"),
}
"""Named feature sets: name -> groups. ``rays`` and ``rays+control`` are the paper's Fig. 2c-e
settings; ``window``, ``window+control`` and ``window+control+goal`` are Fig. 7's three. The
``+turn`` sets add the (non-paper) ``turn`` group."""

RAY_RANGE = 10
"""Rays look this many cells far; the distance when nothing is in range (paper 3.1)."""
WINDOW_RADIUS = 2
"""The window is ``(2 * WINDOW_RADIUS + 1)`` cells square: 5x5 (paper 3.5)."""
_RAY_DIRECTIONS = ((-1, 0), (0, 1), (1, 0))  # left, ahead, right
_RAY_NAMES = ("left", "ahead", "right")
_PAD = RAY_RANGE  # padding of the layer grids: enough for rays and the window
_WINDOW_OFFSETS = tuple(
    (dx, dy)
    for dy in range(WINDOW_RADIUS, -WINDOW_RADIUS - 1, -1)
    for dx in range(-WINDOW_RADIUS, WINDOW_RADIUS + 1)
)
_STOP = COMMANDS.index("stop")
NO_COMMAND = len(COMMANDS)
"""The index standing for "no previous command" (``World.last_command is None``)."""


def _turn_table() -> np.ndarray:
    """``table[previous, command]``: the ``turn`` group, previous in ``0..NO_COMMAND``."""
    table = np.empty((NO_COMMAND + 1, len(COMMANDS), 2), dtype=np.int8)
    for p in range(NO_COMMAND + 1):
        previous_stops = p in (_STOP, NO_COMMAND)  # no previous command: standing at the start
        for c in range(len(COMMANDS)):
            stops = c == _STOP
            change = not previous_stops and not stops and p != c
            table[p, c] = (1 if change else -1, 1 if previous_stops != stops else -1)
    return table


TURN_TABLE = _turn_table()
TURN_VECTORS = np.array([[-1, -1], [1, -1], [-1, 1], [0, 0]], dtype=np.int8)
"""The distinct values of the ``turn`` group: code -> vector (code 3: a done step)."""
_TURN_CODE = {tuple(v): i for i, v in enumerate(TURN_VECTORS.tolist())}
_TURN_CODE_TABLE = np.array([[_TURN_CODE[tuple(TURN_TABLE[p, c].tolist())]
                              for c in range(len(COMMANDS))] for p in range(NO_COMMAND + 1)],
                            dtype=np.int8)
TURN_DONE = 3


PAPER_FEATURE_SET = "window+control+goal"
"""The paper's full set for the complex world (Fig. 7), Manhattan goal sign."""


def default_feature_set(scenario) -> str:
    """``rays+control`` for the 3-wide worlds without ``down`` (paper 3.2), else the window
    world's set with the *geodesic* goal sign (paper 3.5; the paper's human was told the way to
    the next waypoint, which around walls is the geodesic one; the Manhattan sign of
    :data:`PAPER_FEATURE_SET` misleads around walls: trained on 10 expert demonstrations of
    ``complex`` it got stuck after 2 of 6 waypoints at N=1 and N=5)."""
    if scenario.width == 3 and "down" not in scenario.commands:
        return "rays+control"
    return "window+control+goal-geodesic"


def feature_groups(feature_set: str) -> tuple[str, ...]:
    """The groups of a named feature set; ``KeyError``-free: a ``ValueError`` naming the choices."""
    try:
        return FEATURE_SETS[feature_set]
    except (KeyError, TypeError):
        raise ValueError(
            f"unknown feature set {feature_set!r} (choose from {', '.join(FEATURE_SETS)})"
        ) from None


def _group_names(group: str, scenario) -> list[str]:
    if group == "rays":
        return [f"rays.{ray}.{part}" for ray in _RAY_NAMES for part in ("distance", "type", "speed")]
    if group == "window":
        cells = [f"{dx:+d},{dy:+d}" for dx, dy in _WINDOW_OFFSETS]
        return ([f"window.type[{c}]" for c in cells] + [f"window.dx[{c}]" for c in cells]
                + [f"window.dy[{c}]" for c in cells])
    if group == "control":
        return [f"control.{command}" for command in scenario.commands]
    if group == "goal":
        return ["goal.approach", "goal.reached"]
    if group == "goal-geodesic":
        return ["goal-geodesic.approach", "goal-geodesic.reached"]
    if group == "turn":
        return ["turn.change", "turn.startstop"]
    if group == "done":
        return ["done"]
    raise ValueError(f"unknown feature group {group!r}")


def feature_names(feature_set: str, scenario) -> list[str]:
    """One name per step-feature dimension, in order."""
    return [name for group in feature_groups(feature_set) for name in _group_names(group, scenario)]


def step_dim(feature_set: str, scenario) -> int:
    """``d``: the length of phi for ``feature_set`` on ``scenario``."""
    return len(feature_names(feature_set, scenario))


def phi(world_before: World, command: str, world_after: World,
        feature_set: str | None = None) -> np.ndarray:
    """The step features of ``command`` taken in ``world_before`` and leading to
    ``world_after`` (float32, length :func:`step_dim`); ``feature_set`` ``None`` is the
    scenario's default."""
    scenario = world_before.scenario
    name = default_feature_set(scenario) if feature_set is None else feature_set
    return Featurizer(scenario, name).phi(world_before, command, world_after)


@dataclasses.dataclass(frozen=True, eq=False)
class AgentLayer:
    """The moving agents of one world as grids padded by ``_PAD`` cells, indexed [y, x]."""

    types: np.ndarray
    """int8, (H + 2 PAD, W + 2 PAD): -1 obstacle or closed off-map, 0 free, +1 agent."""
    dx: np.ndarray
    """int8, same shape: the x step of the agent's displayed next move (0 without agent)."""
    dy: np.ndarray
    speed: np.ndarray
    """float32, same shape: the speed the rays report for the agent there."""
    rays: np.ndarray | None = None
    """float32, (H, W, 9): the ``rays`` group for a robot standing on each map cell."""


class Featurizer:
    """Step features of one feature set on one scenario: a reference and a vectorised path.

    Holds only what follows from the scenario (padded static grid, BFS distance maps); it is
    immutable after construction and cheap to share between instances of one scenario.
    """

    def __init__(self, scenario, feature_set: str):
        self.scenario = scenario
        self.feature_set = feature_set
        self.groups = feature_groups(feature_set)
        self.names = feature_names(feature_set, scenario)
        self.dim = len(self.names)
        self.integral = "rays" not in self.groups
        """All features are integers: caches may be int8 (else float32: ray speeds 1/period)."""
        self.dtype = np.int8 if self.integral else np.float32
        self.command_index = {c: i for i, c in enumerate(scenario.commands)}
        self.done_dim = self.names.index("done")
        self.path_dims = tuple(i for i, name in enumerate(self.names)
                               if name.split(".", 1)[0] in PATH_GROUPS)
        """Dimensions of path groups (``turn``): the fast search scores them per path."""
        self._static = self._static_grid()
        self._geodesic = None
        if "goal-geodesic" in self.groups:
            self._geodesic = [geodesic_distances(scenario, w) for w in scenario.waypoints]

    # ---------------------------------------------------------------------------------------
    # Static parts

    def _static_grid(self) -> np.ndarray:
        """int8 (H + 2 PAD, W + 2 PAD): -1 for obstacles and closed off-map cells, 0 otherwise."""
        s = self.scenario
        height, width = s.height, s.width
        ys = np.arange(-_PAD, height + _PAD)[:, None]
        xs = np.arange(-_PAD, width + _PAD)[None, :]
        open_edges = s.open_edges
        closed = np.zeros((height + 2 * _PAD, width + 2 * _PAD), dtype=bool)
        for edge, beyond in (("left", xs < 0), ("right", xs >= width),
                             ("bottom", ys < 0), ("top", ys >= height)):
            if edge not in open_edges:
                closed |= np.broadcast_to(beyond, closed.shape)
        grid = np.where(closed, -1, 0).astype(np.int8)
        grid[_PAD:_PAD + height, _PAD:_PAD + width] = np.where(s.obstacles, -1, 0)
        return grid

    def _agent_speed(self, agent: Agent) -> float:
        motion = self.scenario.agents[agent.index].motion
        if motion.kind == "ahead":
            return float(np.float32(1.0 / motion.period))
        return 0.0 if agent.next_move == "stop" else 1.0

    # ---------------------------------------------------------------------------------------
    # Reference: one step, read straight from the worlds

    def phi(self, before: World, command: str, after: World) -> np.ndarray:
        """phi for one step (the reference implementation, written for reading)."""
        if before.done:  # a finished episode: one constant vector
            out = np.zeros(self.dim, dtype=np.float32)
            out[self.done_dim] = 1.0
            return out
        parts: list[float] = []
        for group in self.groups:
            if group == "rays":
                parts += self._rays_reference(after)
            elif group == "window":
                parts += self._window_reference(after)
            elif group == "control":
                parts += [1.0 if c == command else -1.0 for c in self.scenario.commands]
            elif group in ("goal", "goal-geodesic"):
                parts += self._goal_reference(before, after, geodesic=group == "goal-geodesic")
            elif group == "turn":
                previous = NO_COMMAND if before.last_command is None else COMMANDS.index(before.last_command)
                parts += [float(v) for v in TURN_TABLE[previous, COMMANDS.index(command)]]
            elif group == "done":
                parts.append(0.0)
        return np.asarray(parts, dtype=np.float32)

    def _object_at(self, world: World, cell, speed: bool = True) -> tuple[int, float]:
        """(type, speed) of what ``cell`` holds as perception sees it (speed only if asked)."""
        s = self.scenario
        x, y = cell
        if not s.in_bounds(cell):
            return int(self._static[y + _PAD, x + _PAD]), 0.0
        if s.obstacles[y, x]:
            return -1, 0.0
        agent = world.agent_at(cell)
        if agent is not None:
            return 1, self._agent_speed(agent) if speed else 0.0
        return 0, 0.0

    def _rays_reference(self, world: World) -> list[float]:
        values: list[float] = []
        rx, ry = world.robot
        for dx, dy in _RAY_DIRECTIONS:
            found = (float(RAY_RANGE), 0.0, 0.0)
            for k in range(1, RAY_RANGE + 1):
                kind, speed = self._object_at(world, (rx + k * dx, ry + k * dy))
                if kind != 0:
                    found = (float(k), float(kind), speed)
                    break
            values += found
        return values

    def _window_reference(self, world: World) -> list[float]:
        types, dxs, dys = [], [], []
        rx, ry = world.robot
        for ox, oy in _WINDOW_OFFSETS:
            cell = (rx + ox, ry + oy)
            kind, _ = self._object_at(world, cell, speed=False)
            agent = world.agent_at(cell) if kind == 1 else None
            types.append(float(kind))
            mx, my = DELTAS[agent.next_move] if agent is not None else (0, 0)
            dxs.append(float(mx))
            dys.append(float(my))
        return types + dxs + dys

    def _goal_reference(self, before: World, after: World, geodesic: bool) -> list[float]:
        reached = 1.0 if after.waypoint_index > before.waypoint_index else 0.0
        goal = before.active_waypoint
        if goal is None:
            return [0.0, reached]
        if geodesic:
            dist = self._geodesic[before.waypoint_index]
            d0 = dist[before.robot[1], before.robot[0]]
            d1 = dist[after.robot[1], after.robot[0]]
        else:
            d0 = abs(before.robot[0] - goal[0]) + abs(before.robot[1] - goal[1])
            d1 = abs(after.robot[0] - goal[0]) + abs(after.robot[1] - goal[1])
        return [float(np.sign(int(d0) - int(d1))), reached]

    # ---------------------------------------------------------------------------------------
    # Vectorised: many steps at once

    def layer(self, agents: Sequence[Agent]) -> AgentLayer:
        """The numpy layer of one configuration of moving agents (``World.agents``)."""
        types = self._static.copy()
        dx = np.zeros_like(types)
        dy = np.zeros_like(types)
        speed = np.zeros(types.shape, dtype=np.float32)
        with_speed = "rays" in self.groups
        for agent in agents:
            x, y = agent.position[0] + _PAD, agent.position[1] + _PAD
            types[y, x] = 1
            mx, my = DELTAS[agent.next_move]
            dx[y, x] = mx
            dy[y, x] = my
            if with_speed:
                speed[y, x] = self._agent_speed(agent)
        rays = self._ray_table(types, speed) if "rays" in self.groups else None
        return AgentLayer(types=types, dx=dx, dy=dy, speed=speed, rays=rays)

    def _ray_table(self, types: np.ndarray, speed: np.ndarray) -> np.ndarray:
        """The rays group for a robot on every map cell: (H, W, 9), float32."""
        height, width = self.scenario.height, self.scenario.width
        table = np.zeros((height, width, 9), dtype=np.float32)
        for r, (dx, dy) in enumerate(_RAY_DIRECTIONS):
            dist = np.full((height, width), float(RAY_RANGE), dtype=np.float32)
            kind = np.zeros((height, width), dtype=np.float32)
            spd = np.zeros((height, width), dtype=np.float32)
            for k in range(RAY_RANGE, 0, -1):  # far to near: the nearest object wins
                ys = slice(_PAD + k * dy, _PAD + k * dy + height)
                xs = slice(_PAD + k * dx, _PAD + k * dx + width)
                here = types[ys, xs]
                hit = here != 0
                dist[hit] = k
                kind[hit] = here[hit]
                spd[hit] = speed[ys, xs][hit]
            table[:, :, 3 * r] = dist
            table[:, :, 3 * r + 1] = kind
            table[:, :, 3 * r + 2] = spd
        return table

    def edge_features(self, layers: Sequence[AgentLayer], layer_index: np.ndarray,
                      robot_before: np.ndarray, robot_after: np.ndarray,
                      command_index: np.ndarray, waypoint_before: np.ndarray,
                      waypoint_after: np.ndarray,
                      previous_command: np.ndarray | None = None) -> np.ndarray:
        """phi for ``E`` steps at once, shape (E, d), dtype :attr:`dtype`.

        ``layer_index[e]`` picks the agents of step ``e``'s world after from ``layers``;
        positions are (E, 2) arrays of (x, y); ``command_index`` indexes ``scenario.commands``;
        waypoint indices are ``World.waypoint_index`` before and after the step.
        ``previous_command`` (E,) holds :data:`learch.core.world.COMMANDS` indices of the previous
        commands (:data:`NO_COMMAND` for none) for the path groups; without it their
        dimensions are 0 (the fast search fills them per path, :meth:`turn_codes`).
        """
        n = len(layer_index)
        out = np.empty((n, self.dim), dtype=self.dtype)
        if n == 0:
            return out
        s = self.scenario
        ax = robot_after[:, 0].astype(np.intp)
        ay = robot_after[:, 1].astype(np.intp)
        col = 0
        for group in self.groups:
            if group == "rays":
                tables = np.stack([layer.rays for layer in layers])
                out[:, col:col + 9] = tables[layer_index, ay, ax]
                col += 9
            elif group == "window":
                cells = len(_WINDOW_OFFSETS)
                offsets = np.asarray(_WINDOW_OFFSETS, dtype=np.intp)
                wy = ay[:, None] + _PAD + offsets[None, :, 1]
                wx = ax[:, None] + _PAD + offsets[None, :, 0]
                li = np.asarray(layer_index, dtype=np.intp)[:, None]
                types = np.stack([layer.types for layer in layers])
                dxs = np.stack([layer.dx for layer in layers])
                dys = np.stack([layer.dy for layer in layers])
                out[:, col:col + cells] = types[li, wy, wx]
                out[:, col + cells:col + 2 * cells] = dxs[li, wy, wx]
                out[:, col + 2 * cells:col + 3 * cells] = dys[li, wy, wx]
                col += 3 * cells
            elif group == "control":
                k = len(s.commands)
                block = np.full((n, k), -1, dtype=self.dtype)
                block[np.arange(n), command_index] = 1
                out[:, col:col + k] = block
                col += k
            elif group in ("goal", "goal-geodesic"):
                out[:, col:col + 2] = self._goal_vectorised(
                    robot_before, robot_after, waypoint_before, waypoint_after,
                    geodesic=group == "goal-geodesic")
                col += 2
            elif group == "turn":
                if previous_command is None:
                    out[:, col:col + 2] = 0
                else:
                    commands = self._global_commands[command_index]
                    out[:, col:col + 2] = TURN_TABLE[np.asarray(previous_command, dtype=np.intp), commands]
                col += 2
            elif group == "done":
                out[:, col] = 0
                col += 1
        done = np.asarray(waypoint_before) >= len(s.waypoints)
        if done.any():  # a finished episode: one constant vector
            out[done] = 0
            out[done, self.done_dim] = 1
        return out

    @property
    def _global_commands(self) -> np.ndarray:
        return np.array([COMMANDS.index(c) for c in self.scenario.commands], dtype=np.intp)

    def turn_codes(self, previous_command: np.ndarray, command: np.ndarray,
                   done: np.ndarray) -> np.ndarray:
        """int8 codes into :data:`TURN_VECTORS` of the ``turn`` group of many steps.

        ``previous_command`` and ``command`` are :data:`learch.core.world.COMMANDS` indices
        (previous :data:`NO_COMMAND` for none), ``done`` whether the world before is done.
        """
        codes = _TURN_CODE_TABLE[np.asarray(previous_command, dtype=np.intp),
                                 np.asarray(command, dtype=np.intp)]
        return np.where(done, np.int8(TURN_DONE), codes).astype(np.int8)

    def _goal_vectorised(self, robot_before, robot_after, waypoint_before, waypoint_after,
                         geodesic: bool) -> np.ndarray:
        s = self.scenario
        count = len(s.waypoints)
        reached = (waypoint_after > waypoint_before).astype(np.int64)
        active = waypoint_before < count
        wp = np.minimum(waypoint_before, count - 1).astype(np.intp)
        bx, by = robot_before[:, 0].astype(np.intp), robot_before[:, 1].astype(np.intp)
        ax, ay = robot_after[:, 0].astype(np.intp), robot_after[:, 1].astype(np.intp)
        if geodesic:
            maps = np.stack(self._geodesic)
            d0 = maps[wp, by, bx]
            d1 = maps[wp, ay, ax]
        else:
            goals = np.asarray(s.waypoints, dtype=np.int64)[wp]
            d0 = np.abs(bx - goals[:, 0]) + np.abs(by - goals[:, 1])
            d1 = np.abs(ax - goals[:, 0]) + np.abs(ay - goals[:, 1])
        sign = np.where(active, np.sign(d0 - d1), 0)
        return np.stack([sign, reached], axis=1)


__all__ = [
    "FEATURE_SETS", "GROUPS", "NO_COMMAND", "PAPER_FEATURE_SET", "PATH_GROUPS", "TURN_DONE",
    "TURN_TABLE", "TURN_VECTORS", "RAY_RANGE", "WINDOW_RADIUS", "AgentLayer", "Featurizer",
    "default_feature_set", "feature_groups", "feature_names", "phi", "step_dim",
]
