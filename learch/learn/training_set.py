"""The training set: every instance's candidate graph, concatenated, with cached scores (DESIGN §3).

Instances (DESIGN §3): a demonstration of ``L`` commands, from ``instances_from`` on, gives
one instance per tick ``t`` whose world is not yet done (:func:`demonstration_instances`).
When it reached its last waypoint it is padded with ``N - 1`` ``stop`` steps, so its last
commands make instances too; otherwise only the ``L - N + 1`` full instances count.

:class:`TrainingSet` concatenates the candidate graphs (:mod:`learch.learn.graph`) of every
instance, level by level. The step features of all edges, every depth and every instance, are
kept once per distinct row (demonstrations of one scenario repeat their step features many
times over), and each row's step term is cached per step. Because
``S_{t+1} = S_t + eta_t h_t``, an iteration adds only the new round's stumps to the cache
(:meth:`TrainingSet.add_round`). While every round scores every step alike (the step-shared
cost, DESIGN §7; :func:`learch.learn.model.round_is_shared`) the steps share one cache, so a
round's stumps are added once, not once per step. :meth:`TrainingSet.evaluate` then finds
every instance's loss-augmented argmin ``a*`` and the two first-command errors of the paper
(Algorithm 1, lines 5-6; DESIGN §3 "The three error curves") by segment-wise reductions, equal
to searching each instance on its own (:func:`learch.learn.search.search_graph`).

``train_safety="filter"`` (DESIGN §7, the paper's "eliminate colliding commands when both
training and testing"): each instance's searches, loss-augmented and plain, consider only its
candidates with the fewest predicted collisions (the collision-free ones when there are any),
as the shield does at acting time. The demonstration's features stay the -1 example whatever
its collisions.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from learch.core.world import World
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


class TrainingSet:
    """Every instance's candidate DAG and prefix tree, concatenated; edge scores cached per
    depth and updated one round at a time (DESIGN §3, last paragraph)."""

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
        self.parents = [np.zeros(0, dtype=np.int32) for _ in range(n_steps)]
        self.edges = [np.zeros(0, dtype=np.int32) for _ in range(n_steps)]
        self.first = np.zeros(0, dtype=np.int8)
        """Per candidate: COMMANDS index of its first command."""
        self.loss_numerator = np.zeros(0, dtype=np.int16)
        """Per candidate: summed Manhattan distance to the demonstration (or 0/1 for zero_one)."""
        self.starts = np.zeros(0, dtype=np.int64)
        """Per instance: index of its first candidate."""
        self.segment = np.zeros(0, dtype=np.int32)
        """Per candidate: its instance."""
        self.demo_row = np.zeros(0, dtype=np.int64)
        self.demo_first = np.zeros(0, dtype=np.int8)
        self.collisions = np.zeros(0, dtype=np.int16)
        """Per candidate: the collisions of its predicted steps."""
        self._excluded: np.ndarray | None = None
        self._layout: dict | None = None
        """Index arrays :meth:`evaluate` derives from the tree (rebuilt after :meth:`add`)."""

    @property
    def n_instances(self) -> int:
        return len(self.starts)

    @property
    def n_candidates(self) -> int:
        return len(self.first)

    def _instance_arrays(self, graph: CandidateGraph, demo: Sequence[str]):
        """(first commands, loss numerators, demo row) of one instance's candidates."""
        target = [INDEX[c] for c in demo]
        current = 0
        first = dist = differ = None
        for n in range(self.n_steps):
            parent, edge = graph.parents[n], graph.edges[n]
            commands = graph.commands[n][edge]
            positions = graph.positions[n][edge].astype(np.int64)
            hits = np.flatnonzero((parent == current) & (commands == target[n])) if n else \
                np.flatnonzero(commands == target[0])
            if len(hits) != 1:
                raise ValueError(f"demonstrated sequence {tuple(demo)} is not a valid candidate")
            current = int(hits[0])
            step_distance = np.abs(positions - positions[current]).sum(axis=1)
            if n == 0:
                first, dist, differ = commands, step_distance, commands != target[0]
            else:
                first = first[parent]
                dist = dist[parent] + step_distance
                differ = differ[parent] | (commands != target[n])
        numerator = dist if self.loss == "manhattan" else differ
        return first.astype(np.int8), numerator.astype(np.int16), current

    def add(self, graphs: Sequence[CandidateGraph], demos: Sequence[Sequence[str]],
            rounds: Sequence[Round]) -> None:
        """Append instances; their edge scores get every existing round, in order.

        ``rounds`` are the model's rounds so far (those this set has not seen yet, e.g. a loaded
        model's, also go into the per-path values (``turn``)). Consumes ``graphs``: their index
        arrays are shifted in place.
        """
        for round_ in rounds[self._path_rounds:]:
            self._add_path_round(round_)
        if not graphs:
            return
        n = self.n_steps
        edge_offset = [len(self.row_of[k]) for k in range(n)]
        level_offset = [len(self.parents[k]) for k in range(n)]
        new_parents = [[] for _ in range(n)]
        new_edges = [[] for _ in range(n)]
        firsts, numerators, starts, demo_rows, demo_firsts, hits = [], [], [], [], [], []
        for graph, demo in zip(graphs, demos):
            first, numerator, row = self._instance_arrays(graph, demo)
            hits.append(path_collisions(graph.parents, graph.edges, graph.collisions).astype(np.int16))
            starts.append(level_offset[-1])
            demo_rows.append(level_offset[-1] + row)
            demo_firsts.append(INDEX[demo[0]])
            firsts.append(first)
            numerators.append(numerator)
            for k in range(n):  # shifted in place: the graphs are this call's own temporaries
                edges_k, parents_k = graph.edges[k], graph.parents[k]
                edges_k += np.int32(edge_offset[k])
                if k:
                    parents_k += np.int32(level_offset[k - 1])
                new_edges[k].append(edges_k)
                new_parents[k].append(parents_k)
            for k in range(n):
                edge_offset[k] += len(graph.features[k])
                level_offset[k] += len(graph.edges[k])
        self._add_rows(graphs, rounds)
        for k in range(n):
            self.parents[k] = np.concatenate([self.parents[k]] + new_parents[k])
            self.edges[k] = np.concatenate([self.edges[k]] + new_edges[k])
            if self.path_codes is not None:
                self.path_codes[k] = np.concatenate([self.path_codes[k]]
                                                    + [g.path_codes[k] for g in graphs])
        self.first = np.concatenate([self.first] + firsts)
        self.collisions = np.concatenate([self.collisions] + hits)
        self.loss_numerator = np.concatenate([self.loss_numerator] + numerators)
        self.starts = np.concatenate([self.starts, np.asarray(starts, dtype=np.int64)])
        self.demo_row = np.concatenate([self.demo_row, np.asarray(demo_rows, dtype=np.int64)])
        self.demo_first = np.concatenate([self.demo_first, np.asarray(demo_firsts, dtype=np.int8)])
        counts = np.diff(np.append(self.starts, self.n_candidates))
        self.segment = np.repeat(np.arange(self.n_instances, dtype=np.int32), counts)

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
        self._layout = None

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
        """``l(a, demo)`` of every candidate (as :func:`learch.learn.search.sequence_losses`)."""
        if self.loss == "manhattan":
            return self.loss_numerator / float(self.n_steps * (self.n_steps + 1))
        return self.loss_numerator.astype(np.float64)

    def evaluate(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(a* rows, mismatch with loss, mismatch without loss)`` under the cached scores."""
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
        # candidates lie together (lexicographic order): one minimum per first step.
        best_first = np.minimum.reduceat(costs, layout["first_starts"])
        right = layout["right_first"]
        best_wrong = np.minimum.reduceat(np.where(right, np.inf, best_first), layout["instance_firsts"])
        best_right = np.minimum.reduceat(np.where(right, best_first, np.inf), layout["instance_firsts"])
        without_loss = best_wrong <= best_right
        objective = np.subtract(costs, self.losses(), out=costs)  # C - l, in place
        a_star = _segment_first_argmin(objective, self.starts, layout["counts"])
        with_loss = self.first[a_star] != self.demo_first
        return a_star, with_loss, without_loss

    def _tree_layout(self) -> dict:
        """Index arrays of the concatenated tree, derived once after each :meth:`add`."""
        if self._layout is None:
            self._excluded = self._colliding() if self.train_safety == "filter" else None
            children = child_counts(self.parents)
            root = np.arange(len(self.parents[0]), dtype=np.int32)  # each candidate's first step
            for n in range(1, self.n_steps):
                root = np.repeat(root, children[n])
            first_starts = np.flatnonzero(root[1:] != root[:-1]) + 1
            first_starts = np.concatenate([np.zeros(min(len(root), 1), dtype=np.int64), first_starts])
            self._layout = {
                "children": children,
                "counts": np.diff(np.append(self.starts, self.n_candidates)),
                "first_starts": first_starts,
                "right_first": self.first[first_starts] == self.demo_first[self.segment[first_starts]],
                "instance_firsts": np.searchsorted(first_starts, self.starts),
            }
        return self._layout

    def _colliding(self) -> np.ndarray:
        """Per candidate: it has more collisions than its instance's fewest (``filter``)."""
        fewest = np.minimum.reduceat(self.collisions, self.starts)
        return self.collisions > fewest[self.segment]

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


__all__ = ["TrainingSet", "demonstration_instances"]
