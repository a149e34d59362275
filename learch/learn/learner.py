"""The multi-step LEARCH learner (DESIGN §3; paper Algorithm 1, sections 3.1, 3.3 and 3.5).

Shaped like scikit-learn's AdaBoost: :class:`Learch` stores its parameters in ``__init__``
(validated in :meth:`Learch.fit`), ``fit`` clears earlier results and returns ``self``, fitted
attributes end in ``_``, and :meth:`Learch.staged_models` lets a caller watch the model grow.

One iteration of Algorithm 1:

1. For every instance (a recorded world and the demonstrated commands ``t .. t+N-1``) find the
   loss-augmented argmin ``a* = argmin_a C(F(a)) - l(a, demo)`` (lines 5-6). Its sequence
   features are a **+1** example (raise the cost there), the demonstration's a **-1** example.
2. Refinement (line 9): drop the pairs whose two examples have identical features (``a*`` is
   the demonstration: same features, opposite labels). ``refine="never"``, ``"always"``, or
   ``"auto"``: on, and staying on, from the iteration after the classifier's training error
   exceeded ``refine_threshold`` (paper 3.1: 0.4) or AdaBoost refused the data set.
3. ``h_t`` (line 10) is ``sklearn.ensemble.AdaBoostClassifier`` over depth-1 decision trees;
   scikit-learn's binary decision function is ``sum_k w_k (+-2) / sum_k w_k``, so
   ``h_t = decision_function / 2``, in [-1, 1]. When no stump beats chance scikit-learn raises
   ``ValueError: ... worse than random``: the round is recorded with ``updated=False`` and
   ``auto`` refinement switches on. A refined data set with no pairs is no update either.
4. ``S_{t+1} = S_t + eta_t h_t`` (line 11). Step sizes: ``eta_t = step_size / sqrt(t)`` with
   ``step_schedule="sqrt"`` (default), ``eta_t = step_size`` with ``"constant"``; ``t`` counts
   iterations from 1 over ``fit`` and every later ``partial_fit``.

How the defaults were chosen (training data only, never the evaluation starts): 10 expert
demonstrations of ``complex`` (``Demonstrator("smooth", noise=0.1)``, seeds 1..10, from its
listed starts), 30 iterations, policies rolled out from 6 other free cells of ``complex``
(not its listed starts, not the reproduction's held-out test starts). Default feature set
(geodesic goal): ``sqrt`` succeeded from all 6 at N=1 and N=5 as ``constant`` did, with fewer
direction changes (21.3 vs 24.7 at N=1, 17.0 vs 18.7 at N=5). Adding ``turn`` cut N=5's to
14.8 but made N=1 fail from every cell (stuck), so the default feature set has no ``turn``.

Instances (DESIGN §3): a demonstration of ``L`` commands, from ``instances_from`` on, gives
one instance per tick ``t`` whose world is not yet done. When it reached its last waypoint it
is padded with ``N - 1`` ``stop`` steps, so its last commands make instances too; otherwise
only the ``L - N + 1`` full instances count.

Errors (the paper's three, on the **first** command; :class:`IterationRecord`): the
classifier's training error on its data set; ``error_with_loss`` (``a*`` vs demonstration)
and ``error_without_loss`` (plain argmin vs demonstration; an instance whose set of argmin
first commands is not exactly the demonstrated command is one mismatch, so with ``S = 0``
every instance with two or more valid commands mismatches). Both are measured on the model
*after* the iteration's update, so ``history_[i]`` describes model ``i + 1`` of
:meth:`staged_models` and the last record the final model.

Acting is receding horizon: :meth:`Learch.act` returns the first command of
``argmin_a C(F(a))`` without loss; ties go to the lexicographically first sequence in
:data:`learch.core.world.COMMANDS` order, so a model without rounds takes the first valid command
of ``up, left, stop, right, down``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Callable, Iterable, Iterator, Sequence

import numpy as np
from sklearn.ensemble import AdaBoostClassifier
from sklearn.tree import DecisionTreeClassifier

from learch.learn.features import FEATURE_SETS, TURN_VECTORS, Featurizer, default_feature_set
from learch.learn.model_file import ModelError, read_model, write_model
from learch.learn.search import (
    LOSSES,
    CandidateGraph,
    LogCostmap,
    Round,
    add_round,
    best_first_command,
    build_graph,
    exhaustive_search,
    first_argmin,
    prefix_sums,
    search_graph,
    sequence_features,
)
from learch.core.world import COMMANDS, World

REFINE_MODES = ("never", "always", "auto")
STEP_SCHEDULES = ("constant", "sqrt")
SEARCHES = ("fast", "exhaustive")
_WORSE_THAN_RANDOM = "worse than random"
_COMMAND_INDEX = {c: i for i, c in enumerate(COMMANDS)}

__all__ = ["IterationRecord", "Learch", "ModelError", "Plan", "REFINE_MODES", "STEP_SCHEDULES"]


@dataclasses.dataclass(frozen=True)
class IterationRecord:
    """What one iteration of Algorithm 1 did, and the errors of the model after it."""

    iteration: int
    """1-based, counted over ``fit`` and every later ``partial_fit``."""
    classifier_error: float
    """AdaBoost's training error on its data set; NaN when there was no update."""
    error_with_loss: float
    """Fraction of instances whose loss-augmented argmin's first command is not the demonstrated one."""
    error_without_loss: float
    """Fraction of instances whose plain argmin set of first commands is not exactly the demonstrated one."""
    mismatches_with_loss: int
    mismatches_without_loss: int
    refined: bool
    """Refinement (line 9) was applied to this iteration's data set."""
    updated: bool
    """A round was added to the log-costmap."""
    n_instances: int
    n_pairs: int
    """Example pairs given to AdaBoost (after refinement)."""
    eta: float
    seconds: float

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class Plan:
    """The cheapest valid sequence from one world, and every candidate's cost (for the UI)."""

    commands: tuple[str, ...]
    cost: float
    """``C = exp(S)`` of the best sequence."""
    log_cost: float
    candidates: tuple[tuple[tuple[str, ...], float], ...]
    """Every valid sequence with its cost, in lexicographic order."""

    @property
    def first_command_costs(self) -> dict[str, float]:
        """The best cost of the sequences starting with each valid first command."""
        best: dict[str, float] = {}
        for sequence, cost in self.candidates:
            if sequence[0] not in best or cost < best[sequence[0]]:
                best[sequence[0]] = cost
        return best


# --------------------------------------------------------------------------------------------
# Instances and their caches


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


class _TrainingSet:
    """Every instance's candidate DAG and prefix tree, concatenated; edge scores cached per
    depth and updated one round at a time (DESIGN §3, last paragraph)."""

    def __init__(self, n_steps: int, step_dim: int, loss: str, path_dims: tuple = ()):
        self.n_steps = n_steps
        self.loss = loss
        self.path_dims = tuple(path_dims)
        """Dimensions scored per prefix (``turn``): edge scores leave their stumps out."""
        self._off_path = tuple(j for j in range(step_dim) if j not in self.path_dims)
        self.turn = [np.zeros(0, dtype=np.int8) for _ in range(n_steps)] if path_dims else None
        """Per level: ``turn`` code of every prefix (see :class:`CandidateGraph`)."""
        self._turn_X = np.zeros((len(TURN_VECTORS), step_dim), dtype=np.float32)
        self._turn_X[:, list(self.path_dims)] = TURN_VECTORS[:, :len(self.path_dims)]
        self.turn_values = [np.zeros(len(TURN_VECTORS)) for _ in range(n_steps)]
        """Per step: the path part of the step term for each ``turn`` code, cached like ``scores``."""
        self.features = [np.zeros((0, step_dim), dtype=np.int8) for _ in range(n_steps)]
        self.scores = [np.zeros(0) for _ in range(n_steps)]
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
        self._wrong_first: np.ndarray | None = None

    @property
    def n_instances(self) -> int:
        return len(self.starts)

    @property
    def n_candidates(self) -> int:
        return len(self.first)

    def _instance_arrays(self, graph: CandidateGraph, demo: Sequence[str]):
        """(first commands, loss numerators, demo row) of one instance's candidates."""
        target = [_COMMAND_INDEX[c] for c in demo]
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

        Consumes ``graphs``: their index arrays are shifted in place.
        """
        if not graphs:
            return
        n = self.n_steps
        edge_offset = [len(self.features[k]) for k in range(n)]
        level_offset = [len(self.parents[k]) for k in range(n)]
        new_parents = [[] for _ in range(n)]
        new_edges = [[] for _ in range(n)]
        firsts, numerators, starts, demo_rows, demo_firsts = [], [], [], [], []
        for graph, demo in zip(graphs, demos):
            first, numerator, row = self._instance_arrays(graph, demo)
            starts.append(level_offset[-1])
            demo_rows.append(level_offset[-1] + row)
            demo_firsts.append(_COMMAND_INDEX[demo[0]])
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
        for k in range(n):
            added = np.concatenate([g.features[k] for g in graphs])
            dtype = np.result_type(self.features[k].dtype, added.dtype)
            scores = np.zeros(len(added))
            for round_ in rounds:
                add_round(scores, added, k, round_, self.path_dims)
            self.features[k] = np.concatenate([self.features[k].astype(dtype, copy=False), added.astype(dtype)])
            self.scores[k] = np.concatenate([self.scores[k], scores])
            self.parents[k] = np.concatenate([self.parents[k]] + new_parents[k])
            self.edges[k] = np.concatenate([self.edges[k]] + new_edges[k])
            if self.turn is not None:
                self.turn[k] = np.concatenate([self.turn[k]] + [g.turn[k] for g in graphs])
        self.first = np.concatenate([self.first] + firsts)
        self.loss_numerator = np.concatenate([self.loss_numerator] + numerators)
        self.starts = np.concatenate([self.starts, np.asarray(starts, dtype=np.int64)])
        self.demo_row = np.concatenate([self.demo_row, np.asarray(demo_rows, dtype=np.int64)])
        self.demo_first = np.concatenate([self.demo_first, np.asarray(demo_firsts, dtype=np.int8)])
        counts = np.diff(np.append(self.starts, self.n_candidates))
        self.segment = np.repeat(np.arange(self.n_instances, dtype=np.int32), counts)

    def add_round(self, round_: Round) -> None:
        for k in range(self.n_steps):
            add_round(self.scores[k], self.features[k], k, round_, self.path_dims)
            if self.turn is not None:
                add_round(self.turn_values[k], self._turn_X, k, round_, self._off_path)

    def losses(self) -> np.ndarray:
        """``l(a, demo)`` of every candidate (as :func:`learch.learn.search.sequence_losses`)."""
        if self.loss == "manhattan":
            return self.loss_numerator / float(self.n_steps * (self.n_steps + 1))
        return self.loss_numerator.astype(np.float64)

    def evaluate(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(a* rows, mismatch with loss, mismatch without loss)`` under the cached scores."""
        levels = None if self.turn is None else [
            self.turn_values[k][self.turn[k]] for k in range(self.n_steps)]
        costs = prefix_sums(self.parents, self.edges, self.scores, levels)
        np.exp(costs, out=costs)
        if self._wrong_first is None or len(self._wrong_first) != self.n_candidates:
            self._wrong_first = self.first != self.demo_first[self.segment]
        buffer = self.losses()  # a fresh float64 array, reused below to keep the peak low
        np.subtract(costs, buffer, out=buffer)
        a_star = _segment_first_argmin(buffer, self.starts, self.segment)
        with_loss = self.first[a_star] != self.demo_first
        # Some minimiser starts with another command iff the best such candidate is no worse
        # than the best candidate starting with the demonstrated command.
        np.copyto(buffer, np.inf)
        np.copyto(buffer, costs, where=self._wrong_first)
        best_wrong = np.minimum.reduceat(buffer, self.starts)
        np.copyto(buffer, costs)
        buffer[self._wrong_first] = np.inf
        best_right = np.minimum.reduceat(buffer, self.starts)
        without_loss = best_wrong <= best_right
        return a_star, with_loss, without_loss

    def sequence_features(self, rows: np.ndarray) -> np.ndarray:
        return sequence_features(self.parents, self.edges, self.features, rows, self.turn,
                                 self.path_dims)


def _segment_first_argmin(values: np.ndarray, starts: np.ndarray, segment: np.ndarray) -> np.ndarray:
    """The first index of each segment's minimum (segments begin at ``starts``)."""
    minimum = np.minimum.reduceat(values, starts)
    hits = np.flatnonzero(np.equal(values, minimum[segment]))
    return hits[np.searchsorted(hits, starts)]


def rounds_from_adaboost(ada: AdaBoostClassifier, eta: float) -> Round:
    """A fitted binary AdaBoost over stumps as a plain :class:`Round` (``h = decision / 2``)."""
    classes = ada.classes_
    total = float(np.sum(ada.estimator_weights_))
    features, thresholds, lefts, rights, weights = [], [], [], [], []
    for estimator, weight in zip(ada.estimators_, ada.estimator_weights_):
        tree = estimator.tree_
        outputs = [float(classes[int(np.argmax(tree.value[node][0]))]) for node in range(tree.node_count)]
        if tree.node_count == 1 or tree.feature[0] < 0:  # no split: a constant stump
            features.append(0)
            thresholds.append(0.0)
            lefts.append(outputs[0])
            rights.append(outputs[0])
        else:
            features.append(int(tree.feature[0]))
            thresholds.append(float(tree.threshold[0]))
            lefts.append(outputs[int(tree.children_left[0])])
            rights.append(outputs[int(tree.children_right[0])])
        weights.append(float(weight) / total)
    return Round(
        eta=float(eta),
        feature=np.asarray(features, dtype=np.int64),
        threshold=np.asarray(thresholds, dtype=np.float64),
        left=np.asarray(lefts, dtype=np.float64),
        right=np.asarray(rights, dtype=np.float64),
        weight=np.asarray(weights, dtype=np.float64),
    )


# --------------------------------------------------------------------------------------------
# The learner


class Learch:
    """Multi-step LEARCH (paper Algorithm 1) with AdaBoost stumps and data-set refinement.

    Parameters (stored as given; :meth:`fit` validates them):

    ``n_steps`` N (1..5 in the paper); ``feature_set`` a name of
    :data:`learch.learn.features.FEATURE_SETS` (``None``: :func:`learch.learn.features.default_feature_set`
    of the first demonstration's scenario; the paper's own set is
    :data:`learch.learn.features.PAPER_FEATURE_SET`); ``n_iter`` iterations per ``fit``; ``step_size`` and ``step_schedule``
    (``constant`` or ``sqrt``); ``n_stumps`` AdaBoost estimators per round; ``refine``
    (``never``, ``always``, ``auto``) with ``refine_threshold``; ``loss`` (``manhattan``,
    ``zero_one``); ``random_state`` (each round's AdaBoost gets a seed derived from it and the
    iteration number); ``search`` (``fast`` or ``exhaustive``, the reference, for acting).

    Fitted attributes: ``feature_set_``, ``step_dim_``, ``rounds_`` (list of :class:`Round`),
    ``history_`` (list of :class:`IterationRecord`), ``refine_active_``, ``n_instances_``.
    """

    def __init__(self, n_steps: int = 1, feature_set: str | None = None, n_iter: int = 30,
                 step_size: float = 1.0, n_stumps: int = 10, refine: str = "auto",
                 loss: str = "manhattan", random_state: int | None = 0,
                 refine_threshold: float = 0.4, step_schedule: str = "sqrt",
                 search: str = "fast"):
        self.n_steps = n_steps
        self.feature_set = feature_set
        self.n_iter = n_iter
        self.step_size = step_size
        self.n_stumps = n_stumps
        self.refine = refine
        self.loss = loss
        self.random_state = random_state
        self.refine_threshold = refine_threshold
        self.step_schedule = step_schedule
        self.search = search
        self._featurizers: dict = {}
        self._training: _TrainingSet | None = None
        self._current = None

    # ---------------------------------------------------------------------------------------
    # Parameters

    _PARAMS = ("n_steps", "feature_set", "n_iter", "step_size", "n_stumps", "refine", "loss",
               "random_state", "refine_threshold", "step_schedule", "search")

    def get_params(self, deep: bool = True) -> dict:
        return {name: getattr(self, name) for name in self._PARAMS}

    def set_params(self, **params) -> "Learch":
        for name, value in params.items():
            if name not in self._PARAMS:
                raise ValueError(f"unknown parameter {name!r} of Learch")
            setattr(self, name, value)
        return self

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"Learch({args})"

    def _validate(self) -> None:
        def integer(name, minimum):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
                raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")

        integer("n_steps", 1)
        integer("n_iter", 0)
        integer("n_stumps", 1)
        if self.feature_set is not None and self.feature_set not in FEATURE_SETS:
            raise ValueError(f"feature_set must be one of {', '.join(FEATURE_SETS)} or None, "
                             f"got {self.feature_set!r}")
        if isinstance(self.step_size, bool) or not isinstance(self.step_size, (int, float)) \
                or not math.isfinite(self.step_size) or self.step_size <= 0:
            raise ValueError(f"step_size must be a positive number, got {self.step_size!r}")
        for name, choices in (("refine", REFINE_MODES), ("loss", LOSSES),
                              ("step_schedule", STEP_SCHEDULES), ("search", SEARCHES)):
            if getattr(self, name) not in choices:
                raise ValueError(f"{name} must be one of {', '.join(choices)}, got {getattr(self, name)!r}")
        threshold = self.refine_threshold
        if isinstance(threshold, bool) or not isinstance(threshold, (int, float)) \
                or not 0.0 <= threshold <= 1.0:
            raise ValueError(f"refine_threshold must be a number in [0, 1], got {threshold!r}")
        if self.random_state is not None and (isinstance(self.random_state, bool)
                                              or not isinstance(self.random_state, (int, np.integer))):
            raise ValueError(f"random_state must be an integer or None, got {self.random_state!r}")

    # ---------------------------------------------------------------------------------------
    # Fitted state

    @property
    def is_fitted(self) -> bool:
        return hasattr(self, "rounds_")

    @property
    def model_(self) -> LogCostmap:
        """The log-costmap ``S`` as plain data."""
        if not self.is_fitted:
            raise AttributeError("model_: the model is not fitted (call fit first)")
        key = (id(self.rounds_), len(self.rounds_), self.n_steps, self.step_dim_)
        cached = self.__dict__.get("_costmap_cache")
        if cached is None or cached[0] != key:
            cached = (key, LogCostmap(self.n_steps, self.step_dim_, tuple(self.rounds_)))
            self._costmap_cache = cached
        return cached[1]

    _LAYER_CACHE_LIMIT = 100_000

    def _layer_cache(self, featurizer: Featurizer) -> dict:
        """Memo of future agent layers per featurizer (pure: keyed by the agents' state)."""
        caches = self.__dict__.setdefault("_layer_caches", {})
        cache = caches.setdefault(featurizer, {})
        if len(cache) > self._LAYER_CACHE_LIMIT:
            cache.clear()
        return cache

    def _featurizer(self, scenario) -> Featurizer:
        name = self.feature_set_ if self.is_fitted else (
            self.feature_set if self.feature_set is not None else default_feature_set(scenario))
        key = (scenario, name)
        featurizer = self._featurizers.get(key)
        if featurizer is None:
            featurizer = Featurizer(scenario, name)
            if self.is_fitted and featurizer.dim != self.step_dim_:
                raise ModelError(
                    f"model with feature set {name!r} has {self.step_dim_} features per step, "
                    f"scenario {scenario.name!r} gives {featurizer.dim} (its commands differ: "
                    f"{', '.join(scenario.commands)})")
            self._featurizers[key] = featurizer
        return featurizer

    def _reset(self) -> None:
        for name in ("feature_set_", "step_dim_", "rounds_", "history_", "refine_active_",
                     "n_instances_"):
            self.__dict__.pop(name, None)
        self._training = None
        self._current = None
        self._featurizers = {}
        self._layer_caches = {}

    def _initialise(self, demos: Sequence) -> None:
        first = demos[0].scenario
        self.feature_set_ = self.feature_set if self.feature_set is not None else default_feature_set(first)
        self.step_dim_ = Featurizer(first, self.feature_set_).dim
        self.rounds_ = []
        self.history_ = []
        self.refine_active_ = self.refine == "always"
        self.n_instances_ = 0

    @classmethod
    def from_costmap(cls, costmap: LogCostmap, feature_set: str, **params) -> "Learch":
        """A fitted model acting by a given log-costmap (e.g. a hand-made cost for tests)."""
        model = cls(n_steps=costmap.n_steps, feature_set=feature_set, **params)
        model.feature_set_ = feature_set
        model.step_dim_ = costmap.step_dim
        model.rounds_ = list(costmap.rounds)
        model.history_ = []
        model.refine_active_ = model.refine == "always"
        model.n_instances_ = 0
        return model

    # ---------------------------------------------------------------------------------------
    # Training

    def fit(self, demos: Iterable, callback: Callable[[IterationRecord], None] | None = None) -> "Learch":
        """Train from scratch on ``demos`` for ``n_iter`` iterations; returns ``self``."""
        self._validate()
        demos = self._check_demos(demos)
        self._reset()
        self._initialise(demos)
        self._add_instances(demos)
        self._run(self.n_iter, callback)
        return self

    def partial_fit(self, new_demos: Iterable, n_iter: int | None = None,
                    callback: Callable[[IterationRecord], None] | None = None) -> "Learch":
        """Add the instances of ``new_demos`` and continue from the current log-costmap for
        ``n_iter`` iterations (default ``self.n_iter``); on an unfitted model, like ``fit``."""
        self._validate()
        demos = self._check_demos(new_demos, allow_empty=self.is_fitted)
        if n_iter is None:
            n_iter = self.n_iter
        if isinstance(n_iter, bool) or not isinstance(n_iter, (int, np.integer)) or n_iter < 0:
            raise ValueError(f"n_iter must be an integer >= 0, got {n_iter!r}")
        if not self.is_fitted:
            self._initialise(demos)
        self._add_instances(demos)
        self._run(n_iter, callback)
        return self

    @staticmethod
    def _check_demos(demos: Iterable, allow_empty: bool = False) -> list:
        demos = list(demos)
        if not demos and not allow_empty:
            raise ValueError("no demonstrations given")
        for i, demo in enumerate(demos):
            if not hasattr(demo, "worlds") or not hasattr(demo, "commands"):
                raise ValueError(f"demos[{i}] is not a Demonstration: {type(demo).__name__}")
        return demos

    def _add_instances(self, demos: Sequence) -> None:
        if not demos:
            return
        if self._training is None:
            path_dims = self._featurizer(demos[0].scenario).path_dims
            self._training = _TrainingSet(self.n_steps, self.step_dim_, self.loss, path_dims)
        graphs, sequences = [], []
        for demo in demos:
            featurizer = self._featurizer(demo.scenario)
            cache = self._layer_cache(featurizer)
            for world, commands in demonstration_instances(demo, self.n_steps):
                graphs.append(build_graph(world, self.n_steps, featurizer, layer_cache=cache))
                sequences.append(commands)
        self._training.add(graphs, sequences, self.rounds_)
        self.n_instances_ = self._training.n_instances
        self._current = None

    def _eta(self, iteration: int) -> float:
        if self.step_schedule == "sqrt":
            return float(self.step_size) / math.sqrt(iteration)
        return float(self.step_size)

    def _seed(self, iteration: int) -> int | None:
        if self.random_state is None:
            return None
        return int(np.random.SeedSequence([int(self.random_state), iteration]).generate_state(1)[0])

    def _run(self, n_iter: int, callback) -> None:
        data = self._training
        if data is None or data.n_instances == 0:
            if n_iter > 0:
                raise ValueError(
                    f"no training instances: every demonstration is shorter than n_steps={self.n_steps} "
                    "and does not reach its last waypoint")
            return
        if self._current is None:
            self._current = data.evaluate()
        for _ in range(n_iter):
            began = time.perf_counter()
            iteration = len(self.history_) + 1
            eta = self._eta(iteration)
            a_star, _, _ = self._current
            positive = data.sequence_features(a_star)
            negative = data.sequence_features(data.demo_row)
            refined = self.refine == "always" or (self.refine == "auto" and self.refine_active_)
            if refined:
                keep = ~np.all(positive == negative, axis=1)
                positive, negative = positive[keep], negative[keep]
            n_pairs = len(positive)
            classifier_error = math.nan
            updated = refused = False
            if n_pairs > 0:
                X = np.concatenate([positive, negative]).astype(np.float32)
                y = np.concatenate([np.ones(n_pairs, dtype=np.int64), -np.ones(n_pairs, dtype=np.int64)])
                ada = AdaBoostClassifier(estimator=DecisionTreeClassifier(max_depth=1),
                                         n_estimators=int(self.n_stumps),
                                         random_state=self._seed(iteration))
                try:
                    ada.fit(X, y)
                except ValueError as error:
                    if _WORSE_THAN_RANDOM not in str(error):
                        raise
                    refused = True
                else:
                    classifier_error = float(np.mean(ada.predict(X) != y))
                    round_ = rounds_from_adaboost(ada, eta)
                    self.rounds_.append(round_)
                    data.add_round(round_)
                    updated = True
            if updated:
                self._current = data.evaluate()
            _, with_loss, without_loss = self._current
            n = data.n_instances
            record = IterationRecord(
                iteration=iteration,
                classifier_error=classifier_error,
                error_with_loss=float(with_loss.sum()) / n,
                error_without_loss=float(without_loss.sum()) / n,
                mismatches_with_loss=int(with_loss.sum()),
                mismatches_without_loss=int(without_loss.sum()),
                refined=bool(refined),
                updated=updated,
                n_instances=n,
                n_pairs=int(n_pairs),
                eta=eta,
                seconds=time.perf_counter() - began,
            )
            self.history_.append(record)
            if self.refine == "auto" and (refused or (updated and classifier_error > self.refine_threshold)):
                self.refine_active_ = True
            if callback is not None:
                callback(record)

    # ---------------------------------------------------------------------------------------
    # Acting

    def _costmap(self, scenario) -> tuple[LogCostmap, Featurizer]:
        featurizer = self._featurizer(scenario)
        if self.is_fitted:
            return self.model_, featurizer
        return LogCostmap(self.n_steps, featurizer.dim), featurizer

    def act(self, world: World) -> str:
        """The receding-horizon command: first command of ``argmin_a C(F(a))``, no loss."""
        if self.search == "exhaustive":
            return act_exhaustive(self, world)
        model, featurizer = self._costmap(world.scenario)
        return best_first_command(world, model, featurizer, self._layer_cache(featurizer))

    def plan(self, world: World) -> Plan:
        """The best sequence, its cost, and every valid candidate with its cost."""
        model, featurizer = self._costmap(world.scenario)
        if self.search == "exhaustive":
            result = exhaustive_search(world, model, featurizer)
        else:
            graph = build_graph(world, model.n_steps, featurizer, self._layer_cache(featurizer))
            result = search_graph(graph, model)
        costs = result.costs
        best = first_argmin(costs)
        sequences = [tuple(COMMANDS[i] for i in row) for row in result.commands.tolist()]
        return Plan(
            commands=sequences[best],
            cost=float(costs[best]),
            log_cost=float(result.log_costs[best]),
            candidates=tuple(zip(sequences, costs.tolist())),
        )

    def staged_models(self) -> Iterator["Learch"]:
        """The model after each iteration of ``history_`` (like ``staged_predict``)."""
        rounds = 0
        for i, record in enumerate(self.history_):
            rounds += bool(record.updated)
            yield self._snapshot(rounds, i + 1)

    def _snapshot(self, n_rounds: int, n_records: int) -> "Learch":
        copy = Learch(**self.get_params())
        copy.feature_set_ = self.feature_set_
        copy.step_dim_ = self.step_dim_
        copy.rounds_ = list(self.rounds_[:n_rounds])
        copy.history_ = list(self.history_[:n_records])
        copy.refine_active_ = self._refine_active_after(copy.history_)
        copy.n_instances_ = self.n_instances_
        copy._featurizers = self._featurizers
        return copy

    def _refine_active_after(self, records: Sequence[IterationRecord]) -> bool:
        """Whether refinement is on after ``records`` (``auto``: a refusal or a high error)."""
        if self.refine != "auto":
            return self.refine == "always"
        return any((r.n_pairs > 0 and not r.updated) or
                   (r.updated and r.classifier_error > self.refine_threshold) for r in records)

    # ---------------------------------------------------------------------------------------
    # Persistence

    def save(self, path: str | Path) -> Path:
        """Write the model as JSON, atomically (see :mod:`learch.learn.model_file`)."""
        if not self.is_fitted:
            raise ModelError(f"{path}: cannot save an unfitted model (call fit first)")
        return write_model(path, self)

    @classmethod
    def load(cls, path: str | Path) -> "Learch":
        """Load a model saved by :meth:`save`; it acts exactly as the saved one."""
        data = read_model(path)
        model = cls(**data["params"])
        model.feature_set_ = data["feature_set"]
        model.step_dim_ = data["step_dim"]
        model.rounds_ = list(data["rounds"])
        model.history_ = [IterationRecord(**record) for record in data["history"]]
        model.refine_active_ = data["refine_active"]
        model.n_instances_ = data["n_instances"]
        return model


def act_exhaustive(model: Learch, world: World) -> str:
    """``model.act(world)`` by the exhaustive reference search (for benchmarks and tests)."""
    costmap, featurizer = model._costmap(world.scenario)
    result = exhaustive_search(world, costmap, featurizer)
    return result.sequence(first_argmin(result.costs))[0]
