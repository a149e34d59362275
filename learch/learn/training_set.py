"""The training set: every instance's candidate graph, concatenated, with cached scores (docs/design.md §3).

Instances (docs/design.md §3): a demonstration of ``L`` commands, from ``instances_from`` on, gives
one instance per tick ``t`` whose world is not yet done (:func:`demonstration_instances`).
When it reached its last waypoint it is padded with ``N - 1`` ``stop`` steps, so its last
commands make instances too; otherwise only the ``L - N + 1`` full instances count.

Demonstrations of one scenario pass the same states over and over (20,000 instances of
``complex`` hold fewer than 4,000 distinct states and about 10,000 distinct instances), so
:class:`TrainingSet` keeps each distinct *state* (:func:`state_key`: what decides its
candidate graph) once, and each distinct *instance* (a state and a demonstrated sequence) once
with its multiplicity: its caches grow with distinct states, not instances. It concatenates
the candidate graphs (:mod:`learch.learn.graph`) of the states, level by level. The step
features of all edges, every depth and every state, are kept once per distinct row as the
small integers they are, and each row's step term is cached per step. Because
``S_{t+1} = S_t + eta_t h_t``, an iteration adds only the new round's stumps to the cache
(:meth:`TrainingSet.add_round`). While every round scores every step alike (the step-shared
cost, docs/design.md §7; :func:`learch.learn.model.round_is_shared`) the steps share one cache, so a
round's stumps are added once, not once per step. :meth:`TrainingSet.evaluate` then scores
every state's candidates once and finds every distinct instance's loss-augmented argmin
``a*`` and the two first-command errors of the paper (Algorithm 1, lines 5-6; docs/design.md §3 "The
three error curves") by segment-wise reductions, equal to searching each instance on its own
(:func:`learch.learn.search.search_graph`). Instances that are one distinct instance have the
same ``a*`` and errors: the learner counts them by ``weights`` and gives AdaBoost each of their
examples once, weighted (:func:`learch.learn.boosting.boost`).

``train_safety="filter"`` (docs/design.md §7, the paper's "eliminate colliding commands when both
training and testing"): each instance's searches, loss-augmented and plain, consider only its
candidates with the fewest predicted collisions (the collision-free ones when there are any),
as the shield does at acting time. The demonstration's features stay the -1 example whatever
its collisions.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from learch.core.world import COMMANDS, World
from learch.learn.command_index import INDEX
from learch.learn.features import PathFeatures
from learch.learn.graph import (
    CandidateGraph,
    child_counts,
    path_collisions,
    prefix_sums,
    sequence_features,
)
from learch.learn.model import Round, add_round, round_is_shared


def demonstration_instances(demo, n_steps: int) -> list[tuple[World, tuple[str, ...]]]:
    """``(world at t, demonstrated commands t .. t+N-1)`` for every instance of ``demo``."""
    worlds = demo.worlds()
    commands = tuple(demo.commands)
    length = len(commands)
    if worlds[-1].done:
        padded = commands + ("stop",) * (n_steps - 1)
        ticks = range(demo.instances_from, length)
    else:
        padded = commands
        ticks = range(demo.instances_from, length - n_steps + 1)
    return [(worlds[t], padded[t:t + n_steps]) for t in ticks if not worlds[t].done]


def state_key(world: World, path_dims: tuple) -> tuple:
    """What decides an instance's candidate graph: its scenario, the world's future
    (``World.key()``) and, with path features (``turn``), the previous command."""
    return (world.scenario, world.key(), world.last_command if path_dims else None)


class TrainingSet:
    """The distinct states' candidate DAGs and prefix trees, concatenated, and the distinct
    instances over them with their multiplicities; edge scores cached per depth and updated
    one round at a time (docs/design.md §3, last paragraph).

    A *state* is what decides a candidate graph (:func:`state_key`): demonstrations of one
    scenario pass the same states over and over, so each state's graph is built, kept and
    scored once. A distinct *instance* is a state with one demonstrated sequence; ``weights``
    counts the instances it stands for. Every instance of a distinct instance has the same
    ``a*`` and errors, so the learner counts them by weight and gives AdaBoost each example
    once with its weight (:func:`learch.learn.boosting.boost`).
    """

    def __init__(self, n_steps: int, step_dim: int, loss: str, path: PathFeatures | None = None,
                 train_safety: str = "off"):
        self.n_steps = n_steps
        self.loss = loss
        self.train_safety = train_safety
        """``"filter"``: the searches keep to each instance's fewest-collision candidates."""
        self.path = path
        """The featurizer's path groups (:class:`learch.learn.features.PathFeatures`), or None."""
        self.path_dims = () if path is None else path.dims
        """Dimensions scored per prefix (``turn``): edge scores leave their stumps out."""
        self._off_path = tuple(j for j in range(step_dim) if j not in self.path_dims)
        self.path_codes = None if path is None else [np.zeros(0, dtype=np.int8)
                                                     for _ in range(n_steps)]
        """Per level: the path code of every prefix (see :class:`CandidateGraph`)."""
        n_codes = 0 if path is None else len(path.vectors)
        self._path_X = np.zeros((n_codes, step_dim), dtype=np.float32)
        if path is not None:
            self._path_X[:, list(path.dims)] = path.vectors
        self.path_values = [np.zeros(n_codes) for _ in range(n_steps)]
        """Per step: the path part of the step term for each path code, cached like
        ``row_scores``."""
        self._path_rounds = 0
        """Rounds folded into ``path_values`` so far."""
        self.step_dim = step_dim
        self.rows = np.zeros((0, step_dim), dtype=np.int8)
        """(U, d): the distinct step-feature rows of the edges (see :func:`distinct_rows`)."""
        self.row_of = [np.zeros(0, dtype=np.int32) for _ in range(n_steps)]
        """Per depth: int32 (E_n,) each edge's row in ``rows``."""
        self.row_scores = [np.zeros(0)] * n_steps
        """Per step: every row's step term under the rounds so far (off the path dimensions);
        one array for every step while every round is step-shared (``_shared``)."""
        self._shared = True
        # The states: their graphs' trees and edges, concatenated level by level.
        self.parents = [np.zeros(0, dtype=np.int32) for _ in range(n_steps)]
        self.edges = [np.zeros(0, dtype=np.int32) for _ in range(n_steps)]
        self.commands = [np.zeros(0, dtype=np.int8) for _ in range(n_steps)]
        """Per depth: int8 (E_n,) COMMANDS index of each edge's command."""
        self.positions = [np.zeros((0, 2), dtype=np.int16) for _ in range(n_steps)]
        """Per depth: int16 (E_n, 2) the robot's cell after each edge."""
        self.first = np.zeros(0, dtype=np.int8)
        """Per candidate: COMMANDS index of its first command."""
        self.collisions = np.zeros(0, dtype=np.int16)
        """Per candidate: the collisions of its predicted steps."""
        self.starts = np.zeros(0, dtype=np.int64)
        """Per state: index of its first candidate."""
        self._bounds = np.zeros((1, 2, n_steps), dtype=np.int64)
        """(S + 1, 2, N): where each state's prefixes (``[:, 0]``, per level) and edges
        (``[:, 1]``, per depth) begin."""
        self._state_of: dict[tuple, int] = {}
        # The distinct instances.
        self.instance_state = np.zeros(0, dtype=np.int32)
        """Per distinct instance: its state."""
        self.weights = np.zeros(0, dtype=np.int64)
        """Per distinct instance: how many instances it stands for."""
        self.demo_row = np.zeros(0, dtype=np.int64)
        """Per distinct instance: the candidate that is its demonstrated sequence."""
        self.demo_first = np.zeros(0, dtype=np.int8)
        self.loss_numerator = np.zeros(0, dtype=np.int16)
        """Per distinct instance, per candidate of its state (instance after instance): summed
        Manhattan distance to the demonstration (or 0/1 for zero_one)."""
        self.instance_index = np.zeros(0, dtype=np.int64)
        """Per instance given to :meth:`add`, in order: its distinct instance."""
        self._instance_of: dict[tuple, int] = {}
        self._excluded: np.ndarray | None = None
        self._layout: dict | None = None
        """Index arrays :meth:`evaluate` derives from the tree (rebuilt after :meth:`add`)."""

    @property
    def n_instances(self) -> int:
        """Instances given to :meth:`add` (every distinct instance counted by its weight)."""
        return len(self.instance_index)

    @property
    def n_states(self) -> int:
        return len(self.starts)

    @property
    def n_candidates(self) -> int:
        """Candidates of the distinct states."""
        return len(self.first)

    @property
    def nbytes(self) -> int:
        """Bytes held by the set's arrays (the cache of :meth:`evaluate` included)."""
        arrays = [v for v in vars(self).values() if isinstance(v, np.ndarray)]
        arrays += [a for v in vars(self).values() if isinstance(v, list) for a in v
                   if isinstance(a, np.ndarray)]
        arrays += list((self._layout or {}).values())
        return sum(a.nbytes for a in arrays if isinstance(a, np.ndarray))

    def add(self, worlds: Sequence[World], demos: Sequence[Sequence[str]],
            rounds: Sequence[Round], build: Callable[[World], CandidateGraph]) -> None:
        """Append instances (``worlds[i]`` with the demonstrated commands ``demos[i]``); a new
        state's graph is ``build(world)`` and its edge scores get every existing round, in order.

        ``rounds`` are the model's rounds so far (those this set has not seen yet, e.g. a loaded
        model's, also go into the per-path values (``turn``)).
        """
        for round_ in rounds[self._path_rounds:]:
            self._add_path_round(round_)
        new_states: list[World] = []
        new_instances: list[tuple[int, tuple[str, ...]]] = []
        index = np.empty(len(worlds), dtype=np.int64)
        for i, (world, demo) in enumerate(zip(worlds, demos)):
            key = state_key(world, self.path_dims)
            state = self._state_of.get(key)
            if state is None:
                state = self._state_of[key] = self.n_states + len(new_states)
                new_states.append(world)
            instance_key = (state, tuple(demo))
            distinct = self._instance_of.get(instance_key)
            if distinct is None:
                distinct = self._instance_of[instance_key] = len(self.weights) + len(new_instances)
                new_instances.append(instance_key)
            index[i] = distinct
        if new_states:
            self._add_states([build(world) for world in new_states], rounds)
        if new_instances:
            self._add_instances(new_instances)
        self.weights += np.bincount(index, minlength=len(self.weights)).astype(np.int64)
        self.instance_index = np.concatenate([self.instance_index, index])
        self._layout = None

    def _add_states(self, graphs: Sequence[CandidateGraph], rounds: Sequence[Round]) -> None:
        """Append the states' graphs, their indices shifted to the concatenated arrays."""
        n = self.n_steps
        bounds = [self._bounds[-1]]
        firsts, hits, starts = [], [], []
        new = {name: [[] for _ in range(n)] for name in ("parents", "edges", "commands", "positions")}
        for graph in graphs:
            level, edge = bounds[-1]
            starts.append(level[-1])
            hits.append(path_collisions(graph.parents, graph.edges, graph.collisions).astype(np.int16))
            first = graph.commands[0][graph.edges[0]]
            for k in range(1, n):
                first = first[graph.parents[k]]
            firsts.append(first.astype(np.int8))
            for k in range(n):  # the graph's own arrays are left alone (they may be shared)
                new["edges"][k].append(graph.edges[k] + np.int32(edge[k]))
                new["parents"][k].append(graph.parents[k] + np.int32(level[k - 1]) if k
                                         else graph.parents[k])
                new["commands"][k].append(graph.commands[k])
                new["positions"][k].append(graph.positions[k])
            bounds.append(np.stack([level + [len(graph.edges[k]) for k in range(n)],
                                    edge + [len(graph.features[k]) for k in range(n)]]))
        self._add_rows(graphs, rounds)
        for name, parts in new.items():
            setattr(self, name, [np.concatenate([getattr(self, name)[k]] + parts[k]) for k in range(n)])
        if self.path_codes is not None:
            self.path_codes = [np.concatenate([self.path_codes[k]] + [g.path_codes[k] for g in graphs])
                               for k in range(n)]
        self.first = np.concatenate([self.first] + firsts)
        self.collisions = np.concatenate([self.collisions] + hits)
        self.starts = np.concatenate([self.starts, np.asarray(starts, dtype=np.int64)])
        self._bounds = np.concatenate([self._bounds, np.stack(bounds[1:])])

    def _state_tree(self, state: int) -> tuple[list, list, list, list]:
        """``(parents, edges, commands, positions)`` of one state, indexed as in its own graph."""
        (level, edge), (level_end, edge_end) = self._bounds[state], self._bounds[state + 1]
        parents, edges, commands, positions = [], [], [], []
        for k in range(self.n_steps):
            parent = self.parents[k][level[k]:level_end[k]]
            parents.append(parent - level[k - 1] if k else parent)
            edges.append(self.edges[k][level[k]:level_end[k]] - edge[k])
            commands.append(self.commands[k][edge[k]:edge_end[k]])
            positions.append(self.positions[k][edge[k]:edge_end[k]])
        return parents, edges, commands, positions

    def _add_instances(self, instances: Sequence[tuple[int, tuple[str, ...]]]) -> None:
        numerators, demo_rows = [], []
        for state, demo in instances:
            numerator, row = self._loss_numerators(*self._state_tree(state), demo)
            numerators.append(numerator)
            demo_rows.append(self.starts[state] + row)
        states = np.asarray([state for state, _ in instances], dtype=np.int32)
        self.instance_state = np.concatenate([self.instance_state, states])
        self.weights = np.concatenate([self.weights, np.zeros(len(instances), dtype=np.int64)])
        self.demo_row = np.concatenate([self.demo_row, np.asarray(demo_rows, dtype=np.int64)])
        self.demo_first = np.concatenate([self.demo_first, np.asarray(
            [INDEX[demo[0]] for _, demo in instances], dtype=np.int8)])
        self.loss_numerator = np.concatenate([self.loss_numerator] + numerators)

    def _loss_numerators(self, parents, edges, commands, positions, demo: Sequence[str]):
        """(loss numerators, demo row) of one instance's candidates, from its state's tree."""
        target = [INDEX[c] for c in demo]
        current = 0
        dist = differ = None
        for n in range(self.n_steps):
            parent, edge = parents[n], edges[n]
            step_commands = commands[n][edge]
            cells = positions[n][edge].astype(np.int64)
            hits = np.flatnonzero((parent == current) & (step_commands == target[n])) if n else \
                np.flatnonzero(step_commands == target[0])
            if len(hits) != 1:
                raise ValueError(f"demonstrated sequence {tuple(demo)} is not a valid candidate")
            current = int(hits[0])
            step_distance = np.abs(cells - cells[current]).sum(axis=1)
            if n == 0:
                dist, differ = step_distance, step_commands != target[0]
            else:
                dist = dist[parent] + step_distance
                differ = differ[parent] | (step_commands != target[n])
        numerator = dist if self.loss == "manhattan" else differ
        return numerator.astype(np.int16), current

    def _add_rows(self, graphs: Sequence[CandidateGraph], rounds: Sequence[Round]) -> None:
        """The graphs' edge features as rows (distinct within the batch), scored by ``rounds``."""
        n = self.n_steps
        sizes = [sum(len(g.features[k]) for g in graphs) for k in range(n)]
        rows, inverse = distinct_rows(np.concatenate([g.features[k] for k in range(n) for g in graphs]))
        inverse = (inverse + len(self.rows)).astype(np.int32)
        bounds = np.cumsum([0] + sizes)
        for k in range(n):
            self.row_of[k] = np.concatenate([self.row_of[k], inverse[bounds[k]:bounds[k + 1]]])
        if not all(round_is_shared(r, n, self.step_dim) for r in rounds):
            self._unshare()
        steps = [0] if self._shared else range(n)
        added = []
        for k in steps:
            scores = np.zeros(len(rows))
            for round_ in rounds:
                add_round(scores, rows, k, round_, self.path_dims)
            added.append(np.concatenate([self.row_scores[k], scores]))
        self.row_scores = added * n if self._shared else added
        dtype = np.result_type(self.rows.dtype, rows.dtype)
        self.rows = np.concatenate([self.rows.astype(dtype, copy=False), rows.astype(dtype, copy=False)])

    def _unshare(self) -> None:
        """From now on each step has its own cached scores (a round scored steps differently)."""
        if self._shared:
            self.row_scores = [self.row_scores[0].copy() for _ in range(self.n_steps)]
            self._shared = False

    def add_round(self, round_: Round) -> None:
        """One more round of the model: its stumps go into every cached score (once for all
        steps while the steps share their cache)."""
        if self._shared and not round_is_shared(round_, self.n_steps, self.step_dim):
            self._unshare()
        for k in [0] if self._shared else range(self.n_steps):
            add_round(self.row_scores[k], self.rows, k, round_, self.path_dims)
        self._add_path_round(round_)

    def _add_path_round(self, round_: Round) -> None:
        if self.path_codes is not None:
            for k in range(self.n_steps):
                add_round(self.path_values[k], self._path_X, k, round_, self._off_path)
        self._path_rounds += 1

    def losses(self) -> np.ndarray:
        """``l(a, demo)`` of every distinct instance's candidates, instance after instance (as
        :func:`learch.learn.search.sequence_losses`)."""
        if self.loss == "manhattan":
            return self.loss_numerator / float(self.n_steps * (self.n_steps + 1))
        return self.loss_numerator.astype(np.float64)

    def evaluate(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per distinct instance: ``(a* rows, mismatch with loss, mismatch without loss)``
        under the cached scores; a row is a candidate of :attr:`first`."""
        layout = self._tree_layout()
        levels = None if self.path_codes is None else [
            self.path_values[k][self.path_codes[k]] for k in range(self.n_steps)]
        edge_scores = [np.take(self.row_scores[k], self.row_of[k]) for k in range(self.n_steps)]
        costs = prefix_sums(self.parents, self.edges, edge_scores, levels,
                            children=layout["children"])
        np.exp(costs, out=costs)
        if self._excluded is not None:  # excluded candidates cost infinitely much
            costs[self._excluded] = np.inf
        # Some minimiser starts with another command iff the best such candidate is no worse
        # than the best candidate starting with the demonstrated command. A first command's
        # candidates lie together (lexicographic order): one minimum per state and first step.
        best = np.full((self.n_states, len(COMMANDS)), np.inf)
        best[layout["first_state"], layout["first_command"]] = np.minimum.reduceat(
            costs, layout["first_starts"])
        best = best[self.instance_state]
        demonstrated = (np.arange(len(best)), self.demo_first)
        best_right = best[demonstrated]
        best[demonstrated] = np.inf
        without_loss = best.min(axis=1) <= best_right
        objective = np.take(costs, layout["gather"])
        objective -= self.losses()  # C - l, per distinct instance
        a_star = layout["gather"][_segment_first_argmin(objective, layout["instance_starts"],
                                                        layout["counts"])]
        with_loss = self.first[a_star] != self.demo_first
        return a_star.astype(np.int64), with_loss, without_loss

    def _tree_layout(self) -> dict:
        """Index arrays of the concatenated tree, derived once after each :meth:`add`."""
        if self._layout is None:
            state_counts = np.diff(np.append(self.starts, self.n_candidates))
            self._excluded = self._colliding(state_counts) if self.train_safety == "filter" else None
            children = child_counts(self.parents)
            root = np.arange(len(self.parents[0]), dtype=np.int32)  # each candidate's first step
            for n in range(1, self.n_steps):
                root = np.repeat(root, children[n])
            first_starts = np.flatnonzero(root[1:] != root[:-1]) + 1
            first_starts = np.concatenate([np.zeros(min(len(root), 1), dtype=np.int64), first_starts])
            del root
            counts = state_counts[self.instance_state]
            instance_starts = np.cumsum(counts) - counts
            index = np.int32 if self.n_candidates < 2**31 else np.int64
            gather = np.arange(int(counts.sum()), dtype=index)
            gather += np.repeat((self.starts[self.instance_state] - instance_starts).astype(index), counts)
            self._layout = {
                "children": children,
                "first_starts": first_starts,
                "first_state": np.searchsorted(self.starts, first_starts, side="right") - 1,
                "first_command": self.first[first_starts],
                "counts": counts,
                "instance_starts": instance_starts,
                "gather": gather,
            }
        return self._layout

    def _colliding(self, state_counts: np.ndarray) -> np.ndarray:
        """Per candidate: it has more collisions than its state's fewest (``filter``)."""
        fewest = np.minimum.reduceat(self.collisions, self.starts)
        return self.collisions > np.repeat(fewest, state_counts)

    def sequence_features(self, rows: np.ndarray) -> np.ndarray:
        return sequence_features(self.parents, self.edges, self.rows, rows, self.path_codes,
                                 self.path, row_of=self.row_of)


def distinct_rows(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, inverse)``: the distinct rows of ``X`` (M, d) and each row's index among them,
    ``rows[inverse] == X``. Rows are hashed as whole machine words and grouped by hash; the
    grouping is checked, and an unlucky collision falls back to comparing the bytes."""
    X = np.ascontiguousarray(X)
    width = X.shape[1] * X.itemsize
    words = -(-width // 8)
    padded = np.zeros((len(X), words * 8), dtype=np.uint8)
    padded[:, :width] = X.view(np.uint8).reshape(len(X), width)
    _, first, inverse = np.unique(_row_digest(padded.view(np.uint64)), return_index=True,
                                  return_inverse=True)
    rows = X[first]
    if not np.array_equal(rows[inverse.reshape(-1)], X):
        _, first, inverse = np.unique(padded.view(np.dtype((np.void, words * 8))).reshape(-1),
                                      return_index=True, return_inverse=True)
        rows = X[first]
    return rows, inverse.reshape(-1)


def _row_digest(lanes: np.ndarray) -> np.ndarray:
    """A 64-bit hash of each row of machine words (M, W): equal rows, equal hashes."""
    digest = lanes[:, 0].copy() if lanes.shape[1] else np.zeros(len(lanes), dtype=np.uint64)
    for j in range(1, lanes.shape[1]):
        digest *= np.uint64(0x9E3779B97F4A7C15)  # wraps around
        digest += lanes[:, j]
    return digest


def _segment_first_argmin(values: np.ndarray, starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """The first index of each segment's minimum (segments begin at ``starts``, ``counts`` long)."""
    minimum = np.minimum.reduceat(values, starts)
    hits = np.flatnonzero(np.equal(values, np.repeat(minimum, counts)))
    return hits[np.searchsorted(hits, starts)]


__all__ = ["TrainingSet", "demonstration_instances", "state_key"]
