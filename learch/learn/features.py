"""Step features phi(world_before, command, world_after) (docs/design.md §2; paper 3.1 and 3.5).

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
``goal-route`` (2 numbers; beyond the paper, docs/design.md §7)
    The same with the shortest route around static obstacles and the agents standing still in
    the world after the step (:mod:`learch.learn.route`): the way around a trap's blocker.
``collision`` (1 number; beyond the paper, docs/design.md §7)
    1 when the step collides with an agent (the same cell after it, or swapped cells), else 0
    (:mod:`learch.learn.collision`): a cost the learner can put on collisions.
``turn`` (2 numbers; an extension beyond the paper, which has no feature for it)
    Whether the command changes the robot's motion, in -1/+1 form, against the previous
    command (``world_before.last_command``; at the start, with no previous command, the robot
    counts as standing): ``turn.change`` is +1 when both commands move and differ (a change of
    moving direction; ``up`` after ``up`` is -1, a stop in between is not a turn) and
    ``turn.startstop`` +1 when exactly one of the two is ``stop`` (starting or stopping). It is a
    *path* feature: within a sequence it depends on the previous step's command, not only on
    the step's state, so the fast search scores it per candidate path
    (:class:`learch.learn.feature_groups.PathGroup`, :class:`PathFeatures`).
``done`` (1 number, in every feature set)
    1 when ``world_before`` is already done: a padding step after the last waypoint
    (docs/design.md §3, "The episode can end inside the horizon").

**Done steps carry a constant vector.** Once ``world_before`` is done, phi is 0 everywhere
except ``done = 1``, whatever the agents do: every finished step looks alike, so the learner
can give "already finished" one cost per depth and learn that finishing earlier is cheaper
(without it, a multi-step policy next to the last waypoint kept postponing the finish).

:class:`Featurizer` computes phi both ways: :meth:`Featurizer.phi` reads one pair of worlds (the
reference, used by the exhaustive search) and :meth:`Featurizer.edge_features` computes many
steps at once from numpy agent layers (the fast search). Tests check they agree. Each group is
one class in :mod:`learch.learn.feature_groups` (its names, reference and vectorised parts);
commands are :data:`learch.core.world.COMMANDS` indices (:mod:`learch.learn.command_index`).
"""

from __future__ import annotations

from typing import Mapping, Sequence

import dataclasses

import numpy as np

from learch.core.world import DELTAS, Agent, World
from learch.learn.collision import agent_grids
from learch.learn.feature_groups import (
    FEATURE_GROUPS,
    PAD,
    AgentLayer,
    FeatureGroup,
    PathGroup,
    Perception,
    Steps,
)
from learch.learn.route import GoalRoute  # noqa: F401 - registers the goal-route group

class FeatureSets(Mapping):
    """Feature set name -> its groups. A name is registered groups
    (:data:`learch.learn.feature_groups.FEATURE_GROUPS`) joined by ``+``, each once, ``done``
    implied last: any such combination is a key (``"window+turn" in FEATURE_SETS``), read from
    the name itself; iterating lists the documented ones."""

    def __init__(self, documented: Sequence[str]):
        self._documented = tuple(documented)

    def __getitem__(self, name) -> tuple[str, ...]:
        problem = _problem(name)
        if problem:
            raise KeyError(name)
        return (*name.split("+"), "done")

    def __iter__(self):
        return iter(self._documented)

    def __len__(self) -> int:
        return len(self._documented)


def _problem(name) -> str:
    """Why ``name`` is not a feature set (``""`` when it is one)."""
    if not isinstance(name, str) or not name:
        return "expected group names joined by '+'"
    groups = name.split("+")
    for group in groups:
        if group == "done":
            return "'done' is in every feature set: leave it out"
        if group not in FEATURE_GROUPS:
            return f"{group!r} is not a feature group"
    if len(set(groups)) < len(groups):
        return "a group is named twice"
    return ""


FEATURE_SETS = FeatureSets((
    "rays", "rays+control", "rays+control+goal", "window", "window+control",
    "window+control+goal", "window+control+goal-geodesic", "rays+control+turn",
    "window+control+goal+turn", "window+control+goal-geodesic+turn",
    "window+control+goal-geodesic+collision", "window+control+goal-geodesic+turn+collision",
    "window+control+goal-route", "window+control+goal-route+collision",
    "window+control+goal-route+turn", "window+control+goal-route+turn+collision",
))
"""Feature sets: name -> groups, the groups read from the name (:class:`FeatureSets`); the
ones listed are documented. ``rays`` and ``rays+control`` are the paper's Fig. 2c-e settings;
``window``, ``window+control`` and ``window+control+goal`` are Fig. 7's three. The ``+turn``,
``+collision`` and ``goal-route`` sets add the (non-paper) groups of docs/design.md §7."""

PAPER_FEATURE_SET = "window+control+goal"
"""The paper's full set for the complex world (Fig. 7), Manhattan goal sign."""


def default_feature_set(scenario) -> str:
    """``rays+control`` for the 3-wide worlds without ``down`` (paper 3.2), else the window
    world's set with the *geodesic* goal sign (paper 3.5; the paper's human was told the way to
    the next waypoint, which around walls is the geodesic one; the Manhattan sign of
    :data:`PAPER_FEATURE_SET` misleads around walls: on the README's training of ``complex``
    N=5 still finishes every tour with it, but N=1 reaches 1.6 of 6 waypoints on average)."""
    if scenario.width == 3 and "down" not in scenario.commands:
        return "rays+control"
    return "window+control+goal-geodesic"


def feature_groups(feature_set: str) -> tuple[str, ...]:
    """The groups of a feature set; ``KeyError``-free: a ``ValueError`` saying what is wrong."""
    problem = _problem(feature_set)
    if problem:
        raise ValueError(
            f"unknown feature set {feature_set!r}: {problem} (groups: "
            f"{', '.join(g for g in FEATURE_GROUPS if g != 'done')}; e.g. "
            f"{', '.join(FEATURE_SETS)})"
        )
    return FEATURE_SETS[feature_set]


def feature_names(feature_set: str, scenario) -> list[str]:
    """One name per step-feature dimension, in order."""
    return [name for group in feature_groups(feature_set)
            for name in FEATURE_GROUPS[group].names(scenario)]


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
class PathFeatures:
    """The path dimensions of a featurizer, as the fast search scores them: every path group
    (:class:`learch.learn.feature_groups.PathGroup`) is a table over (previous command,
    command), so their values together take a few distinct vectors; a step is one *code*
    into :attr:`vectors`. The candidate graph stores a code per prefix
    (:class:`learch.learn.graph.CandidateGraph`) and scores each code once."""

    dims: tuple[int, ...]
    """The step-feature dimensions of the path groups, in order."""
    vectors: np.ndarray
    """(K, len(dims)), the featurizer's dtype: code -> the values in :attr:`dims`."""
    code_table: np.ndarray
    """int8 (NO_COMMAND + 1, len(COMMANDS)): the code of (previous command, command)."""
    done_code: int
    """The code of a step from a done world (0 in every path dimension)."""

    @classmethod
    def of(cls, tables: Sequence[np.ndarray], dims: Sequence[int], dtype) -> "PathFeatures":
        """From the path groups' tables (:meth:`PathGroup.path_table`, in dimension order);
        codes number the distinct vectors in order of first appearance, done last."""
        joined = np.concatenate(tables, axis=2)
        flat = joined.reshape(-1, joined.shape[2])
        distinct, first, inverse = np.unique(flat, axis=0, return_index=True, return_inverse=True)
        order = np.argsort(first, kind="stable")
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(len(order))
        vectors = np.concatenate([distinct[order], np.zeros((1, flat.shape[1]))]).astype(dtype)
        if len(vectors) > np.iinfo(np.int8).max:
            raise ValueError(f"path groups take {len(vectors)} distinct values: at most 127")
        code_table = rank[np.asarray(inverse).reshape(-1)].reshape(joined.shape[:2]).astype(np.int8)
        return cls(tuple(int(d) for d in dims), vectors, code_table, len(vectors) - 1)

    def codes(self, previous_command: np.ndarray, command: np.ndarray,
              done: np.ndarray) -> np.ndarray:
        """int8 codes of many steps: ``previous_command`` and ``command`` are COMMANDS indices
        (previous NO_COMMAND for none), ``done`` whether the world before is done."""
        codes = self.code_table[np.asarray(previous_command, dtype=np.intp),
                                np.asarray(command, dtype=np.intp)]
        return np.where(done, np.int8(self.done_code), codes).astype(np.int8)


class Featurizer:
    """Step features of one feature set on one scenario: a reference and a vectorised path.

    Holds only what follows from the scenario (padded static grid, BFS distance maps, one
    instance of each group); it is immutable after construction and cheap to share between
    instances of one scenario.
    """

    def __init__(self, scenario, feature_set: str):
        self.scenario = scenario
        self.feature_set = feature_set
        self.groups = feature_groups(feature_set)
        perception = Perception(scenario)
        self._static = perception.static
        self._parts: tuple[FeatureGroup, ...] = tuple(FEATURE_GROUPS[g](perception) for g in self.groups)
        names = [part.names(scenario) for part in self._parts]
        self._widths = tuple(len(n) for n in names)
        self.names = [name for n in names for name in n]
        self.dim = len(self.names)
        self.integral = all(part.integral for part in self._parts)
        """All features are integers: caches may be int8 (else float32: ray speeds 1/period)."""
        self.dtype = np.int8 if self.integral else np.float32
        self.done_dim = self.names.index("done")
        starts = np.cumsum((0,) + self._widths)
        on_path = [(part, start, width) for part, start, width
                   in zip(self._parts, starts, self._widths) if isinstance(part, PathGroup)]
        self.path_dims = tuple(int(i) for _, start, width in on_path
                               for i in range(start, start + width))
        """Dimensions of path groups (``turn``): the fast search scores them per path."""
        self.path = PathFeatures.of([part.path_table() for part, _, _ in on_path],
                                    self.path_dims, self.dtype) if on_path else None
        """The path groups' values by code (:class:`PathFeatures`); ``None`` without any."""

    def phi(self, before: World, command: str, after: World) -> np.ndarray:
        """phi for one step (the reference implementation, written for reading)."""
        if before.done:  # a finished episode: one constant vector
            out = np.zeros(self.dim, dtype=np.float32)
            out[self.done_dim] = 1.0
            return out
        parts: list[float] = []
        for part in self._parts:
            parts += part.reference(before, command, after)
        return np.asarray(parts, dtype=np.float32)

    def layer(self, agents: Sequence[Agent], previous: Sequence[Agent] | None = None) -> AgentLayer:
        """The numpy layer of one configuration of moving agents (``World.agents``). Where
        agents share a cell the first one is seen, as :meth:`World.agent_at` (the reference).
        ``previous`` (the same agents one tick earlier) gives the layer its arrivals, which the
        collision counts need (:mod:`learch.learn.collision`)."""
        types = self._static.copy()
        dx = np.zeros_like(types)
        dy = np.zeros_like(types)
        for agent in reversed(agents):  # the first agent of a shared cell is written last
            x, y = agent.position[0] + PAD, agent.position[1] + PAD
            types[y, x] = 1
            mx, my = DELTAS[agent.next_move]
            dx[y, x] = mx
            dy[y, x] = my
        tables = {}
        for part in self._parts:
            table = part.layer_table(types, agents)
            if table is not None:
                tables[part.name] = table
        count, arrivals = agent_grids(types, agents, previous)
        return AgentLayer(types=types, dx=dx, dy=dy, tables=tables, count=count, arrivals=arrivals)

    def edge_features(self, layers: Sequence[AgentLayer], layer_index: np.ndarray,
                      robot_before: np.ndarray, robot_after: np.ndarray,
                      command: np.ndarray, waypoint_before: np.ndarray,
                      waypoint_after: np.ndarray,
                      previous_command: np.ndarray | None = None) -> np.ndarray:
        """phi for ``E`` steps at once, shape (E, d), dtype :attr:`dtype` (the arguments are
        those of :class:`learch.learn.feature_groups.Steps`; commands are COMMANDS indices)."""
        steps = Steps(layers, layer_index, robot_before, robot_after, command,
                      waypoint_before, waypoint_after, previous_command)
        n = len(layer_index)
        out = np.empty((n, self.dim), dtype=self.dtype)
        if n == 0:
            return out
        col = 0
        for part, width in zip(self._parts, self._widths):
            out[:, col:col + width] = part.vectorised(steps)
            col += width
        done = np.asarray(waypoint_before) >= len(self.scenario.waypoints)
        if done.any():  # a finished episode: one constant vector
            out[done] = 0
            out[done, self.done_dim] = 1
        return out


__all__ = [
    "FEATURE_SETS", "PAPER_FEATURE_SET", "AgentLayer", "FeatureSets", "Featurizer", "PathFeatures",
    "default_feature_set",
    "feature_groups", "feature_names", "phi", "step_dim",
]
