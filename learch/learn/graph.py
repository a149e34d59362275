"""The candidate graph of one world: every valid N-step sequence as a layered DAG (docs/design.md §3).

Candidates at a world are every command sequence of length ``N`` that is valid step by step
(after the last waypoint only ``stop`` is valid, so sequences pad with ``stop``).
:func:`build_graph` builds once per world the layered DAG of distinct step states (merged by
``World.key()``; when :func:`learch.core.world.agents_depend_on_robot` is false the agents are
fixed per tick, nodes are (robot cell, waypoint index) per depth and all transitions and
features are vectorised) and the prefix tree of the sequences over it, in lexicographic
order of command indices (:mod:`learch.learn.command_index`). The stump ensemble is a sum of
per-step terms, so a sequence's score is a sum of edge scores along its path
(:func:`prefix_sums`); :mod:`learch.learn.search` scores graphs, :mod:`learch.learn.training_set`
concatenates the graphs of every training instance.

Every edge also holds its collisions (:mod:`learch.learn.collision`): from the agent layers in
the fixed-agents graph, from ``World.collisions`` in the world-keyed graph; 0 for a step from a
done world. A candidate's collisions are their sum along its path
(:meth:`CandidateGraph.path_collisions`), what the safety shield reads.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Sequence

import numpy as np

from learch.core.world import DELTAS, World, agents_depend_on_robot, step, valid_commands
from learch.learn.collision import collision_counts
from learch.learn.command_index import INDEX, STOP, index_of, indices
from learch.learn.feature_groups import AgentLayer
from learch.learn.features import Featurizer, PathFeatures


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
    """Per depth: int8 (E_n,) COMMANDS index of the edge's command (:mod:`learch.learn.command_index`)."""
    positions: tuple[np.ndarray, ...]
    """Per depth: int16 (E_n, 2) the robot's cell after the edge."""
    parents: tuple[np.ndarray, ...]
    """Per level: int32 (P_n,) index of the prefix one level up (zeros at level 0)."""
    edges: tuple[np.ndarray, ...]
    """Per level: int32 (P_n,) index of the prefix's last edge in the depth-``n`` arrays."""
    path_codes: tuple[np.ndarray, ...] | None = None
    """Per level: int8 (P_n,) code into ``path.vectors`` of the prefix's last step (the path
    groups' values, e.g. ``turn``); ``None`` without path groups. The edges' ``features``
    hold 0 in those dimensions."""
    path: PathFeatures | None = None
    """The featurizer's path dimensions and their values by code."""
    collisions: tuple[np.ndarray, ...] | None = None
    """Per depth: int16 (E_n,) collisions of the edge's step (0 from a done world);
    :func:`build_graph` always fills it."""

    @property
    def n_steps(self) -> int:
        return len(self.edges)

    @property
    def path_dims(self) -> tuple[int, ...]:
        return () if self.path is None else self.path.dims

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

    def path_collisions(self) -> np.ndarray:
        """int32 (P,): the collisions of every candidate, summed along its path."""
        return path_collisions(self.parents, self.edges, self.collisions)


def path_collisions(parents: Sequence[np.ndarray], edges: Sequence[np.ndarray],
                    collisions: Sequence[np.ndarray]) -> np.ndarray:
    """int32 per last-level prefix: its edges' collisions summed along the prefix tree."""
    return prefix_sums(parents, edges, [c.astype(np.int32) for c in collisions])


def prefix_table(parents: Sequence[np.ndarray], rows: np.ndarray) -> np.ndarray:
    """The prefixes, level by level, of the last-level prefixes ``rows`` (P, N)."""
    n_steps = len(parents)
    table = np.empty((len(rows), n_steps), dtype=np.int64)
    index = np.asarray(rows, dtype=np.int64)
    for n in range(n_steps - 1, -1, -1):
        table[:, n] = index
        index = parents[n][index]
    return table


def sequence_features(parents, edges, features, rows: np.ndarray, path_codes=None,
                      path: PathFeatures | None = None, row_of=None) -> np.ndarray:
    """Sequence features (len(rows), N * d) of last-level prefixes ``rows``; the path
    dimensions are filled from the per-level ``path_codes`` (into ``path.vectors``). With
    ``row_of`` (per depth, each edge's row in ``features``, one table for every depth) the
    edges' features are looked up."""
    prefixes = prefix_table(parents, rows)
    blocks = []
    for n in range(len(edges)):
        index = edges[n][prefixes[:, n]]
        block = features[n][index] if row_of is None else features[row_of[n][index]]
        if path_codes is not None and path is not None:
            block = block.copy()
            block[:, list(path.dims)] = path.vectors[path_codes[n][prefixes[:, n]]].astype(block.dtype)
        blocks.append(block)
    return np.concatenate(blocks, axis=1)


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
                level_values: Sequence[np.ndarray] | None = None,
                children: Sequence[np.ndarray | None] | None = None) -> np.ndarray:
    """Sum of per-edge values along every candidate, added in step order (level by level).

    ``level_values`` (per level, (P_n,)) are per-prefix terms (path features): step ``n``'s
    term is then ``edge value + level value``, as :meth:`LogCostmap.step_log_costs` adds them.
    ``children`` (per level ``n >= 1``, how many level-``n`` prefixes extend each level
    ``n - 1`` prefix: :func:`child_counts`) repeats the parents' sums instead of gathering
    them: the same numbers, since every prefix tree here lists a prefix's extensions together,
    in parent order.
    """
    def extended(total: np.ndarray, n: int) -> np.ndarray:
        return total[parents[n]] if children is None else np.repeat(total, children[n])

    if level_values is None:
        total = np.take(edge_values[0], edges[0])
        for n in range(1, len(edges)):
            total = extended(total, n) + np.take(edge_values[n], edges[n])
        return total
    total = np.take(edge_values[0], edges[0]) + level_values[0]
    for n in range(1, len(edges)):
        total = extended(total, n) + (np.take(edge_values[n], edges[n]) + level_values[n])
    return total


def child_counts(parents: Sequence[np.ndarray]) -> list[np.ndarray | None]:
    """Per level ``n >= 1``: how many level-``n`` prefixes extend each level ``n - 1`` prefix
    (``None`` at level 0), for :func:`prefix_sums`."""
    return [None] + [np.bincount(parents[n], minlength=len(parents[n - 1]))
                     for n in range(1, len(parents))]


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
    if featurizer.path is not None:
        graph = dataclasses.replace(graph, path_codes=_path_codes(world, graph, featurizer),
                                    path=featurizer.path)
    return graph


def _path_codes(world: World, graph: CandidateGraph, featurizer: Featurizer) -> tuple:
    """Per level, the path code of every prefix's last step (its previous command is the
    parent prefix's, or ``world.last_command`` at level 0)."""
    codes = []
    previous = np.full(len(graph.edges[0]), index_of(world.last_command))
    command = None
    for n in range(graph.n_steps):
        if n:
            previous = command[graph.parents[n]]
        edge = graph.edges[n]
        command = graph.commands[n][edge].astype(np.intp)
        done = graph.features[n][edge, featurizer.done_dim] == 1
        codes.append(featurizer.path.codes(previous, command, done))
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
            entry = (after, featurizer.layer(after.agents, current.agents), _agents_state(after))
            if layer_cache is not None:
                layer_cache[key] = entry
        current, layer, key = entry
        layers.append(layer)
    return layers


@dataclasses.dataclass(frozen=True, eq=False)
class _Topology:
    """The agent-free part of a fixed-agents graph: its prefix tree and edges. It depends on the
    robot's cell and waypoint only (validity and waypoints are static), so it is memoised per
    ``(robot, waypoint index, N)`` (:func:`_topology`); its arrays are read-only."""

    steps: tuple
    """(before, after, command, waypoint before, waypoint after) of every edge, depth after depth."""
    depth_of: np.ndarray
    done: np.ndarray
    """Per edge: the world before it is done (its step has no collisions)."""
    parents: tuple
    edges: tuple
    commands: tuple
    positions: tuple
    bounds: np.ndarray


_TOPOLOGY_KEY = "graph topologies"
"""The entry of a ``layer_cache`` that holds the memoised :class:`_Topology` of each robot state."""
TOPOLOGY_LIMIT = 4096
"""Topologies memoised per cache at most (then the memo starts afresh)."""


def _topology(world: World, n_steps: int, layer_cache: dict | None) -> _Topology:
    """The memoised :class:`_Topology` of ``world`` (built by :func:`_build_topology`)."""
    memo = None if layer_cache is None else layer_cache.setdefault(_TOPOLOGY_KEY, {})
    key = (world.robot, world.waypoint_index, n_steps)
    topology = None if memo is None else memo.get(key)
    if topology is None:
        topology = _build_topology(world, n_steps)
        if memo is not None:
            if len(memo) >= TOPOLOGY_LIMIT:
                memo.clear()
            memo[key] = topology
    return topology


def _build_topology(world: World, n_steps: int) -> _Topology:
    scenario = world.scenario
    height, width = scenario.height, scenario.width
    n_waypoints = len(scenario.waypoints)
    waypoints = np.asarray(scenario.waypoints, dtype=np.int64).reshape(-1, 2)
    free = np.zeros((height + 2, width + 2), dtype=bool)
    free[1:-1, 1:-1] = ~scenario.obstacles
    cmd_ids = indices(scenario.commands)  # the scenario's commands' COMMANDS indices
    deltas = np.array([DELTAS[c] for c in scenario.commands], dtype=np.int64)
    is_stop = cmd_ids == STOP

    node_pos = np.array([world.robot], dtype=np.int64)
    node_wp = np.array([world.waypoint_index], dtype=np.int64)
    prefix_end = np.zeros(1, dtype=np.int64)
    parts = []  # per depth: (before, after, command, wp before, wp after)
    parents, edges = [], []
    for depth in range(n_steps):
        target = node_pos[:, None, :] + deltas[None, :, :]  # (V, k, 2)
        done = node_wp >= n_waypoints
        valid = np.where(done[:, None], is_stop[None, :],
                         free[target[..., 1] + 1, target[..., 0] + 1])
        src, local = np.nonzero(valid)  # node-major, command-minor: lexicographic
        after = target[src, local]
        wp_before = node_wp[src]
        goal = waypoints[np.minimum(wp_before, n_waypoints - 1)]
        wp_after = wp_before + ((wp_before < n_waypoints) & (after == goal).all(axis=1))
        parts.append((node_pos[src], after, cmd_ids[local], wp_before, wp_after))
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
    joined = tuple(np.concatenate([p[i] for p in parts]) for i in range(5))
    bounds = np.cumsum([0] + sizes)
    split = lambda a: tuple(a[bounds[n]:bounds[n + 1]] for n in range(n_steps))  # noqa: E731
    topology = _Topology(
        steps=joined, depth_of=np.repeat(np.arange(n_steps, dtype=np.intp), sizes),
        done=joined[3] >= n_waypoints, parents=tuple(parents), edges=tuple(edges),
        commands=split(joined[2]), positions=split(joined[1].astype(np.int16)), bounds=bounds)
    for array in (*joined, topology.depth_of, topology.done, *topology.parents, *topology.edges,
                  *topology.commands, *topology.positions, bounds):
        array.flags.writeable = False  # shared by every graph of this robot state
    return topology


def _build_graph_fixed_agents(world: World, n_steps: int, featurizer: Featurizer,
                              layer_cache: dict | None) -> CandidateGraph:
    topology = _topology(world, n_steps, layer_cache)
    layers = _fixed_layers(world, n_steps, featurizer, layer_cache)
    steps = topology.steps
    feats = featurizer.edge_features(layers, topology.depth_of, *steps)
    collisions = collision_counts(layers, topology.depth_of, steps[0], steps[1], steps[2])
    collisions[topology.done] = 0  # a step from a done world: the episode is over
    bounds = topology.bounds
    split = lambda a: tuple(a[bounds[n]:bounds[n + 1]] for n in range(n_steps))  # noqa: E731
    return CandidateGraph(
        features=split(feats),
        commands=topology.commands,
        positions=topology.positions,
        parents=topology.parents,
        edges=topology.edges,
        collisions=split(collisions),
    )


def _build_graph_worlds(world: World, n_steps: int, featurizer: Featurizer) -> CandidateGraph:
    """The DAG with nodes merged by ``World.key()`` (agents that react to the robot)."""
    nodes = [world]
    features, commands, positions, collisions = [], [], [], []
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
            before = nodes[src[e]].agents
            key = (tuple(a.position for a in before), tuple((a.position, a.next_move) for a in after.agents))
            if key not in layer_of:
                layer_of[key] = len(layers)
                layers.append(featurizer.layer(after.agents, before))
            layer_index[e] = layer_of[key]
        src_arr = np.asarray(src, dtype=np.int64)
        after_pos = np.array([w.robot for w in afters], dtype=np.int64).reshape(-1, 2)
        command_ids = np.array([INDEX[c] for c in cmds], dtype=np.int8)
        features.append(featurizer.edge_features(
            layers, layer_index,
            np.array([nodes[v].robot for v in src], dtype=np.int64).reshape(-1, 2), after_pos,
            command_ids,
            np.array([nodes[v].waypoint_index for v in src], dtype=np.int64),
            np.array([w.waypoint_index for w in afters], dtype=np.int64)))
        commands.append(command_ids)
        positions.append(after_pos.astype(np.int16))
        collisions.append(np.array([0 if nodes[v].done else w.collisions - nodes[v].collisions
                                    for v, w in zip(src, afters)], dtype=np.int16))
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
                          tuple(parents), tuple(edges), collisions=tuple(collisions))

