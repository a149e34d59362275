"""Search over N-step command sequences under a log-costmap (DESIGN §3; paper eq. 1, Alg. 1).

Candidates at a world are every command sequence of length ``N`` that is valid step by step
(after the last waypoint only ``stop`` is valid, so sequences pad with ``stop``). A sequence's
feature is the concatenation of phi for steps 1..N (length ``N * d``); its log-cost is
``S(F) = sum_t eta_t h_t(F)`` and its cost ``C = exp(S)``.

* Plain choice: ``argmin_a C(F(a))``. Loss-augmented choice: ``argmin_a C(F(a)) - l(a, demo)``.
* Ties go to the first sequence in lexicographic order over :data:`learch.core.world.COMMANDS`
  indices (``up < left < stop < right < down`` at every step).
* Loss ``manhattan`` (paper eq. 1): ``sum_n |p_n(a) - p_n(demo)|_1 / (2 * sum_{n=1..N} n)``,
  ``p_n`` the robot's cell after ``n`` steps. Loss ``zero_one``: 1 when the command sequences
  differ, 0 otherwise (for ``N = 1``: the first commands differ).

Two searches give the same answer, bit for bit:

* :func:`exhaustive_search`, the reference (the paper's way): simulate every sequence with
  :func:`learch.core.world.step` and featurise it with the reference :meth:`Featurizer.phi`.
* :func:`fast_search`: the model is a sum of decision stumps, each testing one dimension of one
  step, so ``S`` is a sum of per-step terms. :func:`build_graph` builds once per world the
  layered DAG of distinct step states (merged by ``World.key()``; when
  :func:`learch.core.world.agents_depend_on_robot` is false the agents are fixed per tick, nodes are
  (robot cell, waypoint index) per depth and all transitions and features are vectorised).
  Edge scores come from the stumps, sequence scores from summing edge scores along the path
  table.

Both evaluate the model with the same arithmetic: per step, the stumps of that step folded in
model order (:meth:`LogCostmap.step_log_costs`), then the step terms added in step order.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Sequence

import numpy as np

from learch.learn.features import AgentLayer, Featurizer
from learch.core.world import COMMANDS, DELTAS, World, agents_depend_on_robot, step, valid_commands

LOSSES = ("manhattan", "zero_one")
_COMMAND_INDEX = {c: i for i, c in enumerate(COMMANDS)}
_STOP = _COMMAND_INDEX["stop"]


# --------------------------------------------------------------------------------------------
# The model: plain stump tables


@dataclasses.dataclass(frozen=True, eq=False)
class Round:
    """One boosting round ``eta_t * h_t`` as plain data: ``h_t(F) = sum_k weight_k *
    (left_k if F[feature_k] <= threshold_k else right_k)``, outputs ``left, right`` in
    {-1, +1}, weights summing to 1, so ``h_t`` lies in [-1, 1]."""

    eta: float
    feature: np.ndarray
    """int64 (K,): index into the sequence feature, ``n * d + j`` for dimension ``j`` of step ``n``."""
    threshold: np.ndarray
    """float64 (K,)."""
    left: np.ndarray
    """float64 (K,): the stump's output (+1 raise, -1 lower the cost) when ``F <= threshold``."""
    right: np.ndarray
    weight: np.ndarray
    """float64 (K,): the stump's AdaBoost weight divided by the sum of weights."""

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Round):
            return NotImplemented
        return self.eta == other.eta and all(
            np.array_equal(getattr(self, f), getattr(other, f))
            for f in ("feature", "threshold", "left", "right", "weight")
        )

    __hash__ = None  # type: ignore[assignment]

    @property
    def value_left(self) -> np.ndarray:
        """The stumps' contributions to ``S`` when ``F <= threshold``: ``left * (weight * eta)``."""
        return self.left * (self.weight * self.eta)

    @property
    def value_right(self) -> np.ndarray:
        return self.right * (self.weight * self.eta)


@dataclasses.dataclass(frozen=True, eq=False)
class LogCostmap:
    """``S = sum_t eta_t h_t`` over sequence features of ``n_steps * step_dim`` numbers."""

    n_steps: int
    step_dim: int
    rounds: tuple[Round, ...] = ()

    def prefix(self, count: int) -> "LogCostmap":
        """The model after its first ``count`` rounds."""
        return LogCostmap(self.n_steps, self.step_dim, self.rounds[:count])

    @functools.cached_property
    def _stumps_by_step(self) -> dict:
        """step -> (dims, thresholds, value_left, value_right) of its stumps, in model order."""
        if not self.rounds:
            return {}
        feature = np.concatenate([r.feature for r in self.rounds]).astype(np.int64)
        steps = feature // self.step_dim
        dims = feature % self.step_dim
        thresholds = np.concatenate([r.threshold for r in self.rounds])
        lefts = np.concatenate([r.value_left for r in self.rounds])
        rights = np.concatenate([r.value_right for r in self.rounds])
        table = {}
        for n in np.unique(steps):
            mine = np.flatnonzero(steps == n)
            table[int(n)] = (dims[mine], thresholds[mine], lefts[mine], rights[mine])
        return table

    def _split(self, path_dims: tuple) -> dict:
        """step -> ((stumps off ``path_dims``), (stumps on them)), each as the
        ``_stumps_by_step`` entries, in model order."""
        cache = self.__dict__.setdefault("_split_cache", {})
        table = cache.get(path_dims)
        if table is None:
            table = {}
            on_path = np.asarray(path_dims, dtype=np.int64)
            for n, (dims, thresholds, lefts, rights) in self._stumps_by_step.items():
                mask = np.isin(dims, on_path)
                table[n] = tuple((dims[m], thresholds[m], lefts[m], rights[m]) for m in (~mask, mask))
            cache[path_dims] = table
        return table

    @staticmethod
    def _fold(X: np.ndarray, entry) -> np.ndarray:
        dims, thresholds, lefts, rights = entry
        if len(dims) == 0:
            return np.zeros(len(X))
        values = np.where(X[:, dims] <= thresholds, lefts, rights)
        return np.cumsum(values, axis=1)[:, -1]

    def step_log_costs(self, X: np.ndarray, step_index: int, path_dims: tuple = ()) -> np.ndarray:
        """The step-``step_index`` term of ``S`` for rows ``X`` of step features (M, d).

        The stumps of that step are added in model order, starting from 0 (a cumulative sum,
        strictly sequential): exactly what adding one round at a time to a cache computes.
        With ``path_dims`` (the featurizer's path dimensions, e.g. ``turn``) the stumps off
        and on those dimensions are folded separately and the two parts added, in that order
        (:meth:`step_log_cost_parts`): the fast search scores the second part per path.
        """
        if not path_dims:
            entry = self._stumps_by_step.get(step_index)
            if entry is None:
                return np.zeros(len(X))
            return self._fold(X, entry)
        off, on = self.step_log_cost_parts(X, step_index, path_dims)
        return off + on

    def step_log_cost_parts(self, X: np.ndarray, step_index: int,
                            path_dims: tuple) -> tuple[np.ndarray, np.ndarray]:
        """(stumps off ``path_dims``, stumps on them) of the step-``step_index`` term."""
        entry = self._split(tuple(path_dims)).get(step_index)
        if entry is None:
            return np.zeros(len(X)), np.zeros(len(X))
        return self._fold(X, entry[0]), self._fold(X, entry[1])

    def log_cost(self, F: np.ndarray, path_dims: tuple = ()) -> np.ndarray:
        """``S(F)`` for rows of sequence features (M, n_steps * step_dim)."""
        F = np.asarray(F)
        d = self.step_dim
        total = self.step_log_costs(F[:, 0:d], 0, path_dims)
        for n in range(1, self.n_steps):
            total = total + self.step_log_costs(F[:, n * d:(n + 1) * d], n, path_dims)
        return total


def add_round(scores: np.ndarray, X: np.ndarray, step_index: int, round_: Round,
              skip_dims: tuple = ()) -> None:
    """Add one round's stumps of step ``step_index`` to cached step scores, in place (training);
    stumps on ``skip_dims`` (path dimensions, scored per path) are left out."""
    d = X.shape[1]
    steps = round_.feature // d
    dims = round_.feature % d
    lefts, rights = round_.value_left, round_.value_right
    for k in np.flatnonzero(steps == step_index):
        if int(dims[k]) in skip_dims:
            continue
        scores += np.where(X[:, dims[k]] <= round_.threshold[k], lefts[k], rights[k])


# --------------------------------------------------------------------------------------------
# Losses


def sequence_losses(commands: np.ndarray, positions: np.ndarray, demo: int, loss: str) -> np.ndarray:
    """``l(a, demo)`` for every candidate (paper eq. 1 for ``manhattan``).

    ``commands`` (P, N) COMMANDS indices, ``positions`` (P, N, 2) robot cells after each step,
    ``demo`` the row of the demonstrated sequence.
    """
    if loss == "manhattan":
        n_steps = positions.shape[1]
        distance = np.abs(positions.astype(np.int64) - positions[demo].astype(np.int64)).sum(axis=(1, 2))
        return distance / float(n_steps * (n_steps + 1))  # 2 * sum_{n=1..N} n
    if loss == "zero_one":
        return np.any(commands != commands[demo], axis=1).astype(np.float64)
    raise ValueError(f"unknown loss {loss!r} (choose from {', '.join(LOSSES)})")


def first_argmin(values: np.ndarray) -> int:
    """Index of the first minimum (the lexicographic tie-break)."""
    return int(np.flatnonzero(values == values.min())[0])


# --------------------------------------------------------------------------------------------
# Results


@dataclasses.dataclass(frozen=True, eq=False)
class SearchResult:
    """Every candidate of one world with its cost; rows in lexicographic order."""

    commands: np.ndarray
    """int8 (P, N): COMMANDS indices of each candidate sequence."""
    positions: np.ndarray
    """(P, N, 2): the robot's cell after each step."""
    log_costs: np.ndarray
    """float64 (P,): S."""
    losses: np.ndarray | None
    """float64 (P,): l(a, demo) for a loss-augmented search, else None."""

    @property
    def costs(self) -> np.ndarray:
        return np.exp(self.log_costs)

    @property
    def objective(self) -> np.ndarray:
        """``C - l`` (loss-augmented) or ``C``."""
        return self.costs if self.losses is None else self.costs - self.losses

    @property
    def best(self) -> int:
        return first_argmin(self.objective)

    def sequence(self, row: int) -> tuple[str, ...]:
        return tuple(COMMANDS[i] for i in self.commands[row])

    @property
    def best_sequence(self) -> tuple[str, ...]:
        return self.sequence(self.best)

    def argmin_first_commands(self) -> set[str]:
        """First commands of every minimiser of the plain cost ``C`` (ties included)."""
        costs = self.costs
        return {COMMANDS[i] for i in np.unique(self.commands[costs == costs.min(), 0])}


def _demo_row(commands: np.ndarray, demo: Sequence[str]) -> int:
    target = np.array([_COMMAND_INDEX[c] for c in demo], dtype=commands.dtype)
    rows = np.flatnonzero(np.all(commands == target, axis=1))
    if len(rows) == 0:
        raise ValueError(f"demonstrated sequence {tuple(demo)} is not a valid candidate")
    return int(rows[0])


# --------------------------------------------------------------------------------------------
# Exhaustive reference


@dataclasses.dataclass(frozen=True, eq=False)
class Candidates:
    """Every valid sequence from one world, simulated and featurised (the reference)."""

    commands: np.ndarray
    """int8 (P, N)."""
    positions: np.ndarray
    """int64 (P, N, 2)."""
    features: np.ndarray
    """float32 (P, N * d): the sequence features."""


def enumerate_candidates(world: World, n_steps: int, featurizer: Featurizer) -> Candidates:
    """Simulate and featurise every valid N-step sequence from ``world`` (lexicographic)."""
    commands: list[list[int]] = []
    positions: list[list[tuple[int, int]]] = []
    features: list[np.ndarray] = []

    def grow(current: World, prefix: list[int], cells: list, feats: list) -> None:
        if len(prefix) == n_steps:
            commands.append(list(prefix))
            positions.append(list(cells))
            features.append(np.concatenate(feats))
            return
        for command in valid_commands(current):  # COMMANDS order
            after = step(current, command)
            grow(after, prefix + [_COMMAND_INDEX[command]], cells + [after.robot],
                 feats + [featurizer.phi(current, command, after)])

    grow(world, [], [], [])
    return Candidates(
        commands=np.asarray(commands, dtype=np.int8).reshape(-1, n_steps),
        positions=np.asarray(positions, dtype=np.int64).reshape(-1, n_steps, 2),
        features=np.asarray(features, dtype=np.float32).reshape(-1, n_steps * featurizer.dim),
    )


def exhaustive_search(world: World, model: LogCostmap, featurizer: Featurizer,
                      demo: Sequence[str] | None = None, loss: str = "manhattan") -> SearchResult:
    """The reference search: every sequence simulated with ``step`` and scored on its full
    feature vector; ``demo`` (N commands) makes it loss-augmented."""
    candidates = enumerate_candidates(world, model.n_steps, featurizer)
    losses = None
    if demo is not None:
        row = _demo_row(candidates.commands, demo)
        losses = sequence_losses(candidates.commands, candidates.positions, row, loss)
    return SearchResult(
        commands=candidates.commands,
        positions=candidates.positions,
        log_costs=model.log_cost(candidates.features, featurizer.path_dims),
        losses=losses,
    )


# --------------------------------------------------------------------------------------------
# Fast exact search


@dataclasses.dataclass(frozen=True, eq=False)
class CandidateGraph:
    """All valid N-step sequences from one world: a layered DAG of distinct step states and
    the prefix tree of the sequences over it.

    Edges of depth ``n`` (step ``n + 1``) are stored per depth. Level ``n`` of the prefix tree
    holds every valid sequence prefix of length ``n + 1``, in lexicographic order:
    ``parents[n][p]`` is its prefix at level ``n - 1`` and ``edges[n][p]`` its last edge. The
    last level is the candidate sequences.
    """

    features: tuple[np.ndarray, ...]
    """Per depth: (E_n, d) step features of the edges (dtype of the featurizer)."""
    commands: tuple[np.ndarray, ...]
    """Per depth: int8 (E_n,) COMMANDS index of the edge's command."""
    positions: tuple[np.ndarray, ...]
    """Per depth: int16 (E_n, 2) the robot's cell after the edge."""
    parents: tuple[np.ndarray, ...]
    """Per level: int32 (P_n,) index of the prefix one level up (zeros at level 0)."""
    edges: tuple[np.ndarray, ...]
    """Per level: int32 (P_n,) index of the prefix's last edge in the depth-``n`` arrays."""
    turn: tuple[np.ndarray, ...] | None = None
    """Per level: int8 (P_n,) code into :data:`learch.learn.features.TURN_VECTORS` of the prefix's
    last step (the ``turn`` group, a path feature); ``None`` without path features. The
    edges' ``features`` hold 0 in those dimensions."""
    path_dims: tuple[int, ...] = ()
    """The featurizer's path dimensions (where ``turn`` lives in a step feature)."""

    @property
    def n_steps(self) -> int:
        return len(self.edges)

    @property
    def n_candidates(self) -> int:
        return len(self.edges[-1])

    @functools.cached_property
    def paths(self) -> np.ndarray:
        """int32 (P, N): ``paths[p, n]`` is the depth-``n`` edge of candidate ``p``."""
        return path_table(self.parents, self.edges, np.arange(self.n_candidates))

    def path_commands(self) -> np.ndarray:
        return np.stack([self.commands[n][self.paths[:, n]] for n in range(self.n_steps)], axis=1)

    def path_positions(self) -> np.ndarray:
        return np.stack([self.positions[n][self.paths[:, n]] for n in range(self.n_steps)], axis=1)

    def path_features(self, rows: np.ndarray) -> np.ndarray:
        """Sequence features (len(rows), N * d) of the given candidates."""
        return sequence_features(self.parents, self.edges, self.features, rows,
                                 self.turn, self.path_dims)


def prefix_table(parents: Sequence[np.ndarray], rows: np.ndarray) -> np.ndarray:
    """The prefixes, level by level, of the last-level prefixes ``rows`` (P, N)."""
    n_steps = len(parents)
    table = np.empty((len(rows), n_steps), dtype=np.int64)
    index = np.asarray(rows, dtype=np.int64)
    for n in range(n_steps - 1, -1, -1):
        table[:, n] = index
        index = parents[n][index]
    return table


def sequence_features(parents, edges, features, rows: np.ndarray, turn=None,
                      path_dims: tuple = ()) -> np.ndarray:
    """Sequence features (len(rows), N * d) of last-level prefixes ``rows``; the path
    dimensions are filled from the per-level ``turn`` codes."""
    from learch.learn.features import TURN_VECTORS

    prefixes = prefix_table(parents, rows)
    blocks = []
    for n in range(len(edges)):
        block = features[n][edges[n][prefixes[:, n]]]
        if turn is not None and path_dims:
            block = block.copy()
            block[:, list(path_dims)] = TURN_VECTORS[turn[n][prefixes[:, n]]].astype(block.dtype)
        blocks.append(block)
    return np.concatenate(blocks, axis=1)


def turn_level_values(model: "LogCostmap", step_dim: int, path_dims: tuple,
                      step_index: int) -> np.ndarray:
    """The path part of step ``step_index``'s term for each :data:`TURN_VECTORS` code."""
    from learch.learn.features import TURN_VECTORS

    X = np.zeros((len(TURN_VECTORS), step_dim), dtype=np.float32)
    X[:, list(path_dims)] = TURN_VECTORS
    return model.step_log_cost_parts(X, step_index, path_dims)[1]


def path_table(parents: Sequence[np.ndarray], edges: Sequence[np.ndarray], rows: np.ndarray) -> np.ndarray:
    """The edges, depth by depth, of the last-level prefixes ``rows`` (walking up the tree)."""
    n_steps = len(edges)
    table = np.empty((len(rows), n_steps), dtype=np.int32)
    index = np.asarray(rows)
    for n in range(n_steps - 1, -1, -1):
        table[:, n] = edges[n][index]
        index = parents[n][index]
    return table


def prefix_sums(parents: Sequence[np.ndarray], edges: Sequence[np.ndarray],
                edge_values: Sequence[np.ndarray],
                level_values: Sequence[np.ndarray] | None = None) -> np.ndarray:
    """Sum of per-edge values along every candidate, added in step order (level by level).

    ``level_values`` (per level, (P_n,)) are per-prefix terms (path features): step ``n``'s
    term is then ``edge value + level value``, as :meth:`LogCostmap.step_log_costs` adds them.
    """
    if level_values is None:
        total = edge_values[0][edges[0]]
        for n in range(1, len(edges)):
            total = total[parents[n]] + edge_values[n][edges[n]]
        return total
    total = edge_values[0][edges[0]] + level_values[0]
    for n in range(1, len(edges)):
        total = total[parents[n]] + (edge_values[n][edges[n]] + level_values[n])
    return total


def _extend(prefix_end: np.ndarray, out_start: np.ndarray, out_count: np.ndarray):
    """Extend every prefix by each out-edge of its end node, keeping lexicographic order.

    Returns ``(parent, edge)`` of the new level.
    """
    counts = out_count[prefix_end]
    total = int(counts.sum())
    parent = np.repeat(np.arange(len(prefix_end), dtype=np.int32), counts)
    offset = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    edge = (np.repeat(out_start[prefix_end], counts) + offset).astype(np.int32)
    return parent, edge


def build_graph(world: World, n_steps: int, featurizer: Featurizer,
                layer_cache: dict | None = None) -> CandidateGraph:
    """The candidate DAG of ``world`` for ``n_steps`` with per-edge features.

    ``layer_cache`` (any dict, owned by the caller) memoises the agents' future layers for
    scenarios whose agents do not depend on the robot, keyed by the agents' state.
    """
    if n_steps < 1:
        raise ValueError(f"n_steps must be at least 1, got {n_steps}")
    if agents_depend_on_robot(world.scenario):
        graph = _build_graph_worlds(world, n_steps, featurizer)
    else:
        graph = _build_graph_fixed_agents(world, n_steps, featurizer, layer_cache)
    if featurizer.path_dims:
        graph = dataclasses.replace(graph, turn=_turn_codes(world, graph, featurizer),
                                    path_dims=featurizer.path_dims)
    return graph


def _turn_codes(world: World, graph: CandidateGraph, featurizer: Featurizer) -> tuple:
    """Per level, the ``turn`` code of every prefix's last step (its previous command is the
    parent prefix's, or ``world.last_command`` at level 0)."""
    from learch.learn.features import NO_COMMAND

    codes = []
    previous = np.full(len(graph.edges[0]),
                       NO_COMMAND if world.last_command is None else _COMMAND_INDEX[world.last_command])
    command = None
    for n in range(graph.n_steps):
        if n:
            previous = command[graph.parents[n]]
        edge = graph.edges[n]
        command = graph.commands[n][edge].astype(np.intp)
        done = graph.features[n][edge, featurizer.done_dim] == 1
        codes.append(featurizer.turn_codes(previous, command, done))
    return tuple(codes)


def _agents_state(world: World) -> tuple:
    return (world.tick, tuple((a.position, a.next_move) for a in world.agents))


def _fixed_layers(world: World, n_steps: int, featurizer: Featurizer,
                  layer_cache: dict | None) -> list[AgentLayer]:
    """Agent layers of ticks ``t+1 .. t+N`` (agents do not depend on the robot, so stepping
    ``stop``, always valid, gives the agents of every sequence)."""
    layers = []
    current = world
    key = _agents_state(world)
    for _ in range(n_steps):
        entry = None if layer_cache is None else layer_cache.get(key)
        if entry is None:
            after = step(current, "stop")
            entry = (after, featurizer.layer(after.agents), _agents_state(after))
            if layer_cache is not None:
                layer_cache[key] = entry
        current, layer, key = entry
        layers.append(layer)
    return layers


def _build_graph_fixed_agents(world: World, n_steps: int, featurizer: Featurizer,
                              layer_cache: dict | None) -> CandidateGraph:
    scenario = world.scenario
    height, width = scenario.height, scenario.width
    n_waypoints = len(scenario.waypoints)
    waypoints = np.asarray(scenario.waypoints, dtype=np.int64).reshape(-1, 2)
    free = np.zeros((height + 2, width + 2), dtype=bool)
    free[1:-1, 1:-1] = ~scenario.obstacles
    cmd_ids = np.array([_COMMAND_INDEX[c] for c in scenario.commands], dtype=np.int8)
    deltas = np.array([DELTAS[c] for c in scenario.commands], dtype=np.int64)
    is_stop = cmd_ids == _STOP
    layers = _fixed_layers(world, n_steps, featurizer, layer_cache)

    node_pos = np.array([world.robot], dtype=np.int64)
    node_wp = np.array([world.waypoint_index], dtype=np.int64)
    prefix_end = np.zeros(1, dtype=np.int64)
    parts = []  # per depth: (before, after, local command, wp before, wp after)
    parents, edges = [], []
    for depth in range(n_steps):
        target = node_pos[:, None, :] + deltas[None, :, :]  # (V, k, 2)
        done = node_wp >= n_waypoints
        valid = np.where(done[:, None], is_stop[None, :],
                         free[target[..., 1] + 1, target[..., 0] + 1])
        src, cmd = np.nonzero(valid)  # node-major, command-minor: lexicographic
        after = target[src, cmd]
        wp_before = node_wp[src]
        goal = waypoints[np.minimum(wp_before, n_waypoints - 1)]
        wp_after = wp_before + ((wp_before < n_waypoints) & (after == goal).all(axis=1))
        parts.append((node_pos[src], after, cmd, wp_before, wp_after))
        out_count = np.bincount(src, minlength=len(node_pos))
        parent, edge = _extend(prefix_end, np.cumsum(out_count) - out_count, out_count)
        parents.append(parent)
        edges.append(edge)
        if depth + 1 < n_steps:  # merge the edges' end states into the next depth's nodes
            keys = (wp_after * height + after[:, 1]) * width + after[:, 0]
            unique_keys, edge_node = np.unique(keys, return_inverse=True)
            first = np.zeros(len(unique_keys), dtype=np.int64)
            first[edge_node] = np.arange(len(keys))  # any representative: equal keys, equal state
            node_pos = after[first]
            node_wp = wp_after[first]
            prefix_end = edge_node.reshape(-1)[edge]
    sizes = [len(p[0]) for p in parts]
    joined = [np.concatenate([p[i] for p in parts]) for i in range(5)]
    depth_of = np.repeat(np.arange(n_steps, dtype=np.intp), sizes)
    feats = featurizer.edge_features(layers, depth_of, *joined)
    bounds = np.cumsum([0] + sizes)
    split = lambda a: tuple(a[bounds[n]:bounds[n + 1]] for n in range(n_steps))  # noqa: E731
    return CandidateGraph(
        features=split(feats),
        commands=split(cmd_ids[joined[2]]),
        positions=split(joined[1].astype(np.int16)),
        parents=tuple(parents),
        edges=tuple(edges),
    )


def _build_graph_worlds(world: World, n_steps: int, featurizer: Featurizer) -> CandidateGraph:
    """The DAG with nodes merged by ``World.key()`` (agents that react to the robot)."""
    scenario = world.scenario
    local = {c: i for i, c in enumerate(scenario.commands)}
    nodes = [world]
    features, commands, positions = [], [], []
    parents, edges = [], []
    prefix_end = np.zeros(1, dtype=np.int64)
    for depth in range(n_steps):
        src, cmds, afters = [], [], []
        for v, node in enumerate(nodes):
            for command in valid_commands(node):
                src.append(v)
                cmds.append(command)
                afters.append(step(node, command))
        layer_of: dict[tuple, int] = {}
        layers: list[AgentLayer] = []
        layer_index = np.empty(len(afters), dtype=np.intp)
        for e, after in enumerate(afters):
            key = tuple((a.position, a.next_move) for a in after.agents)
            if key not in layer_of:
                layer_of[key] = len(layers)
                layers.append(featurizer.layer(after.agents))
            layer_index[e] = layer_of[key]
        src_arr = np.asarray(src, dtype=np.int64)
        after_pos = np.array([w.robot for w in afters], dtype=np.int64).reshape(-1, 2)
        features.append(featurizer.edge_features(
            layers, layer_index,
            np.array([nodes[v].robot for v in src], dtype=np.int64).reshape(-1, 2), after_pos,
            np.array([local[c] for c in cmds], dtype=np.intp),
            np.array([nodes[v].waypoint_index for v in src], dtype=np.int64),
            np.array([w.waypoint_index for w in afters], dtype=np.int64)))
        commands.append(np.array([_COMMAND_INDEX[c] for c in cmds], dtype=np.int8))
        positions.append(after_pos.astype(np.int16))
        out_count = np.bincount(src_arr, minlength=len(nodes))
        parent, edge = _extend(prefix_end, np.cumsum(out_count) - out_count, out_count)
        parents.append(parent)
        edges.append(edge)
        node_of: dict[tuple, int] = {}
        next_nodes: list[World] = []
        edge_node = np.empty(len(afters), dtype=np.int64)
        for e, after in enumerate(afters):
            key = after.key()
            if key not in node_of:
                node_of[key] = len(next_nodes)
                next_nodes.append(after)
            edge_node[e] = node_of[key]
        nodes = next_nodes
        prefix_end = edge_node[edge]
    return CandidateGraph(tuple(features), tuple(commands), tuple(positions),
                          tuple(parents), tuple(edges))


def graph_log_costs(graph: CandidateGraph, model: LogCostmap) -> np.ndarray:
    """``S`` of every candidate: edge terms per depth, summed along the prefix tree in step order."""
    if model.n_steps != graph.n_steps:
        raise ValueError(f"model has n_steps={model.n_steps}, graph {graph.n_steps}")
    if graph.turn is None:
        edge = [model.step_log_costs(graph.features[n], n) for n in range(graph.n_steps)]
        return prefix_sums(graph.parents, graph.edges, edge)
    dims = graph.path_dims
    edge = [model.step_log_cost_parts(graph.features[n], n, dims)[0] for n in range(graph.n_steps)]
    level = [turn_level_values(model, model.step_dim, dims, n)[graph.turn[n]]
             for n in range(graph.n_steps)]
    return prefix_sums(graph.parents, graph.edges, edge, level)


def search_graph(graph: CandidateGraph, model: LogCostmap, demo: Sequence[str] | None = None,
                 loss: str = "manhattan") -> SearchResult:
    """Score every path of ``graph``; ``demo`` makes it loss-augmented."""
    commands = graph.path_commands()
    positions = graph.path_positions()
    losses = None
    if demo is not None:
        losses = sequence_losses(commands, positions, _demo_row(commands, demo), loss)
    return SearchResult(commands=commands, positions=positions,
                        log_costs=graph_log_costs(graph, model), losses=losses)


def fast_search(world: World, model: LogCostmap, featurizer: Featurizer,
                demo: Sequence[str] | None = None, loss: str = "manhattan") -> SearchResult:
    """The fast exact search: same candidates, same costs as :func:`exhaustive_search`."""
    return search_graph(build_graph(world, model.n_steps, featurizer), model, demo, loss)


def best_first_command(world: World, model: LogCostmap, featurizer: Featurizer,
                       layer_cache: dict | None = None) -> str:
    """The receding-horizon command: first command of ``argmin_a C(F(a))`` (fast path)."""
    graph = build_graph(world, model.n_steps, featurizer, layer_cache)
    costs = np.exp(graph_log_costs(graph, model))
    row = first_argmin(costs)
    index = row
    for n in range(graph.n_steps - 1, 0, -1):
        index = graph.parents[n][index]
    return COMMANDS[int(graph.commands[0][graph.edges[0][index]])]
