"""The trained model as data (docs/design.md §3; paper Algorithm 1, lines 10-11).

A LEARCH model is the log-costmap ``S = sum_t eta_t h_t`` over sequence features: a tuple of
boosting rounds, each a table of decision stumps (:class:`Round`), gathered in a
:class:`LogCostmap`. :func:`rounds_from_adaboost` turns a fitted scikit-learn AdaBoost into
such a round. :class:`IterationRecord` is what one iteration did, :class:`FittedState` all a
fitted :class:`learch.learn.learner.Learch` knows (its model, history and refinement switch);
:mod:`learch.learn.model_file` writes and reads exactly these records.

**AdaBoost's algorithm.** The conversion models discrete SAMME: scikit-learn's binary decision
function is then ``sum_k w_k (+-2) / sum_k w_k`` (each stump votes its class with its weight),
so ``h_t = decision_function / 2`` lies in [-1, 1]. scikit-learn before 1.6 defaults to SAMME.R
(real-valued votes from class probabilities), which this conversion would misread; from 1.6
SAMME is the only algorithm (the ``algorithm`` keyword is deprecated in 1.6 and removed in
1.8). :func:`make_adaboost` passes ``algorithm="SAMME"`` exactly when the installed
scikit-learn still defaults to another algorithm.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import math
import typing
from typing import Any, Mapping

import numpy as np

if typing.TYPE_CHECKING:  # pragma: no cover
    from sklearn.ensemble import AdaBoostClassifier

LOSSES = ("manhattan", "zero_one")
"""The losses a model can be trained with (paper eq. 1; :func:`learch.learn.search.sequence_losses`)."""


# --------------------------------------------------------------------------------------------
# Stump tables


@dataclasses.dataclass(frozen=True, eq=False)
class Round:
    """One boosting round ``eta_t * h_t`` as plain data: ``h_t(F) = sum_k weight_k *
    (left_k if F[feature_k] <= threshold_k else right_k)``, outputs ``left, right`` in
    {-1, +1}. A round of the step-indexed cost has weights summing to exactly 1 on a
    ``2**-52`` grid (:func:`exact_unit_weights`), so ``h_t`` lies in [-1, 1] exactly; a round of the step-shared cost is one per-step round replicated over the ``N``
    steps (:func:`replicate_round`), its weights summing to ``N``. Nothing reads the sum."""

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

    def with_round(self, round_: Round) -> "LogCostmap":
        """The model after one more round (``S_{t+1} = S_t + eta_t h_t``)."""
        return LogCostmap(self.n_steps, self.step_dim, self.rounds + (round_,))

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
        return sequential_sum(np.where(X.T[dims] <= thresholds[:, None], lefts[:, None],
                                       rights[:, None]))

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

    @functools.cached_property
    def step_shared(self) -> bool:
        """Every step holds the same stumps in the same order (the step-shared cost,
        :func:`replicate_round`), so :meth:`step_log_costs` is one function of the step features
        at every step (bit for bit). ``False`` for one step and for a model without rounds."""
        table = self._stumps_by_step
        if self.n_steps < 2 or len(table) != self.n_steps:
            return False
        first = [a.tobytes() for a in table[0]]
        return all([a.tobytes() for a in table[n]] == first for n in range(1, self.n_steps))

    def shared_scorer(self, path_dims: tuple = ()) -> "SharedStepScorer":
        """The memoised per-step scorer of a :attr:`step_shared` model: the step term (its part
        off ``path_dims`` when those are given, as :meth:`step_log_cost_parts`' first part)."""
        if not self.step_shared:
            raise ValueError("shared_scorer needs a step-shared model")
        cache = self.__dict__.setdefault("_scorer_cache", {})
        scorer = cache.get(tuple(path_dims))
        if scorer is None:
            entry = self._split(tuple(path_dims))[0][0] if path_dims else self._stumps_by_step[0]
            scorer = cache[tuple(path_dims)] = SharedStepScorer(*entry)
        return scorer

    def step_scorer(self, step_index: int, path_dims: tuple = ()) -> "SharedStepScorer":
        """The memoised scorer (:class:`SharedStepScorer`, lives as long as the model) of step
        ``step_index``'s term, or of its part off ``path_dims``: :meth:`step_log_costs` or the
        first part of :meth:`step_log_cost_parts`, bit for bit (the fast search's edges)."""
        cache, key = self.__dict__.setdefault("_step_scorer_cache", {}), (step_index, tuple(path_dims))
        if key not in cache:
            entry = (self._split(key[1]).get(step_index, (None,))[0] if path_dims
                     else self._stumps_by_step.get(step_index))
            empty = np.zeros(0)
            cache[key] = SharedStepScorer(*(entry or (empty.astype(np.int64), empty, empty, empty)))
        return cache[key]

    def log_cost(self, F: np.ndarray, path_dims: tuple = ()) -> np.ndarray:
        """``S(F)`` for rows of sequence features (M, n_steps * step_dim)."""
        F = np.asarray(F)
        d = self.step_dim
        total = self.step_log_costs(F[:, 0:d], 0, path_dims)
        for n in range(1, self.n_steps):
            total = total + self.step_log_costs(F[:, n * d:(n + 1) * d], n, path_dims)
        return total


def sequential_sum(values: np.ndarray) -> np.ndarray:
    """``values`` (K, M) summed over ``K`` strictly in order, from 0: ``((v_0 + v_1) + v_2) ...``
    per column (a cumulative sum, never pairwise), so every fold of the same values in the same
    order gives the same bits. Stumps along axis 0 keep each addition one vector operation."""
    return np.cumsum(values, axis=0)[-1]


class SharedStepScorer:
    """The step term of a step-shared model, memoised by the outcomes of its distinct tests.

    A step's term is its stumps' values folded in model order (:meth:`LogCostmap._fold`); it
    depends on a row of step features only through the outcomes of the distinct
    ``(dimension, threshold)`` tests among the stumps (few: AdaBoost picks the same tests over
    and over). Rows with the same outcomes get the same value, so the fold runs once per new
    outcome pattern, from the pattern itself, with the same arithmetic: the values are those
    of :meth:`LogCostmap.step_log_costs`, bit for bit. With at most 64 tests a pattern is one
    64-bit key and the memo (sorted keys and their values, looked up by binary search for
    every row at once) lives as long as the model; with more, the fold runs once per distinct
    pattern of each call.
    """

    MEMO_LIMIT = 50_000

    def __init__(self, dims: np.ndarray, thresholds: np.ndarray, lefts: np.ndarray,
                 rights: np.ndarray):
        tests, self._test_of = np.unique(np.stack([dims.astype(np.float64), thresholds], axis=1),
                                         axis=0, return_inverse=True)
        self._test_of = self._test_of.reshape(-1)
        self._dims = tests[:, 0].astype(np.intp)
        self._thresholds = tests[:, 1]
        self._lefts, self._rights = lefts, rights
        self._memo = (np.zeros(0, dtype=np.uint64), np.zeros(0))
        """(sorted keys, values): replaced whole, never changed (threads may share it)."""

    def _fold(self, outcomes: np.ndarray) -> np.ndarray:
        return sequential_sum(np.where(outcomes.T[self._test_of], self._lefts[:, None],
                                       self._rights[:, None]))

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """The step term of every row of ``X`` (M, d)."""
        if len(self._lefts) == 0:
            return np.zeros(len(X))
        outcomes = X[:, self._dims] <= self._thresholds  # (M, T), as the fold compares
        packed = np.packbits(outcomes, axis=1)
        if packed.shape[1] > 8:  # more than 64 tests: the distinct patterns of this call
            _, first, inverse = np.unique(packed, axis=0, return_index=True, return_inverse=True)
            return self._fold(outcomes[first])[inverse.reshape(-1)]
        lanes = np.zeros((len(X), 8), dtype=np.uint8)
        lanes[:, :packed.shape[1]] = packed
        keys = lanes.view(np.uint64)[:, 0]  # equal keys, equal outcomes
        memo_keys, memo_values = self._memo
        at = np.minimum(np.searchsorted(memo_keys, keys), max(len(memo_keys) - 1, 0))
        known = memo_keys[at] == keys if len(memo_keys) else np.zeros(len(keys), dtype=bool)
        if known.all():
            return memo_values[at]
        missing = np.flatnonzero(~known)
        new_keys, first = np.unique(keys[missing], return_index=True)
        new_values = self._fold(outcomes[missing[first]])
        values = np.empty(len(keys))
        values[known] = memo_values[at[known]]
        values[missing] = new_values[np.searchsorted(new_keys, keys[missing])]
        if len(memo_keys) + len(new_keys) > self.MEMO_LIMIT:
            memo_keys, memo_values = memo_keys[:0], memo_values[:0]
        merged = np.concatenate([memo_keys, new_keys])
        order = np.argsort(merged, kind="stable")
        self._memo = (merged[order], np.concatenate([memo_values, new_values])[order])
        return values


def round_is_shared(round_: Round, n_steps: int, step_dim: int) -> bool:
    """The round scores every step alike: its stumps of each step are those of step 0, in the
    same order (as :func:`replicate_round` makes them). True for one step."""
    feature = np.asarray(round_.feature, dtype=np.int64)
    steps = feature // step_dim
    parts = [feature % step_dim, round_.threshold, round_.value_left, round_.value_right]
    first = None
    for n in range(n_steps):
        mine = steps == n
        key = [np.asarray(a)[mine].tobytes() for a in parts]
        if first is None:
            first = key
        elif key != first:
            return False
    return True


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
# h_t from scikit-learn's AdaBoost


def _samme_keywords() -> dict:
    """``{"algorithm": "SAMME"}`` where scikit-learn defaults to another algorithm (< 1.6),
    else nothing (1.6-1.7 deprecate the keyword, 1.8 removes it; SAMME is then the only one)."""
    from sklearn.ensemble import AdaBoostClassifier

    parameter = inspect.signature(AdaBoostClassifier.__init__).parameters.get("algorithm")
    if parameter is None or parameter.default in ("SAMME", "deprecated"):
        return {}
    return {"algorithm": "SAMME"}


def make_adaboost(n_stumps: int, random_state: int | None) -> "AdaBoostClassifier":
    """A discrete (SAMME) AdaBoost over ``n_stumps`` decision stumps (see the module docstring)."""
    from sklearn.ensemble import AdaBoostClassifier
    from sklearn.tree import DecisionTreeClassifier

    return AdaBoostClassifier(estimator=DecisionTreeClassifier(max_depth=1),
                              n_estimators=int(n_stumps), random_state=random_state,
                              **_samme_keywords())


def rounds_from_adaboost(ada: "AdaBoostClassifier", eta: float) -> Round:
    """A fitted binary SAMME AdaBoost over stumps as a plain :class:`Round` (``h = decision / 2``)."""
    classes = ada.classes_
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
        weights.append(float(weight))
    return Round(
        eta=float(eta),
        feature=np.asarray(features, dtype=np.int64),
        threshold=np.asarray(thresholds, dtype=np.float64),
        left=np.asarray(lefts, dtype=np.float64),
        right=np.asarray(rights, dtype=np.float64),
        weight=exact_unit_weights(weights),
    )


WEIGHT_GRID_BITS = 52
"""Round weights are multiples of ``2**-52`` (:func:`exact_unit_weights`)."""


def exact_unit_weights(raw) -> np.ndarray:
    """Non-negative ``raw`` weights divided by their sum, as multiples of ``2**-52`` that sum to
    exactly 1.

    ``h_t`` is folded stump by stump in floating point (:meth:`LogCostmap._fold`). Plain division
    by the sum leaves weights whose running sum can pass 1 by an ulp (``-1.0000000000000002``
    with scikit-learn 1.9.1's weights on a round where every stump votes -1), so the documented
    bound ``h_t in [-1, 1]`` held only by luck of the data. On the ``2**-52`` grid every partial
    sum of +-weights is a multiple of ``2**-52`` of magnitude at most 1, exactly representable
    in float64: the fold is exact, whatever the signs and the order, and ``|h_t| <= 1`` holds by
    construction. Each weight moves by at most ``2**-53`` (largest-remainder rounding).
    """
    raw = np.asarray(raw, dtype=np.float64)
    if raw.size == 0:
        return raw.copy()
    if not np.all(np.isfinite(raw)) or raw.min() < 0 or raw.sum() <= 0:
        raise ValueError("round weights must be finite, non-negative and not all zero")
    unit = 1 << WEIGHT_GRID_BITS
    total = math.fsum(raw.tolist())
    scaled = [w / total * unit for w in raw.tolist()]
    units = [math.floor(v) for v in scaled]
    short = unit - sum(units)  # 0 <= short <= len(raw): hand the units to the largest remainders
    order = sorted(range(len(raw)), key=lambda k: (units[k] - scaled[k], k))
    for k in order[:short]:
        units[k] += 1
    return np.asarray([u / unit for u in units], dtype=np.float64)


def replicate_round(round_: Round, n_steps: int, step_dim: int) -> Round:
    """A round over one step's ``step_dim`` features as a round over the sequence feature that
    scores every step alike (the step-shared cost, docs/design.md §7): stump ``k`` on dimension ``j``
    becomes ``N`` stumps on ``n * d + j``, same thresholds, outputs and weights, steps in order."""
    feature = np.asarray(round_.feature, dtype=np.int64)
    if len(feature) and (feature.min() < 0 or feature.max() >= step_dim):
        raise ValueError(f"a per-step round tests features 0..{step_dim - 1}, got {feature.max()}")
    tile = lambda a: np.tile(np.asarray(a, dtype=np.float64), n_steps)  # noqa: E731
    return Round(
        eta=round_.eta,
        feature=np.concatenate([n * step_dim + feature for n in range(n_steps)]).astype(np.int64),
        threshold=tile(round_.threshold), left=tile(round_.left), right=tile(round_.right),
        weight=tile(round_.weight),
    )


# --------------------------------------------------------------------------------------------
# What training did, and the fitted state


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
    """Example pairs given to AdaBoost (after refinement); step pairs for the step-shared cost."""
    eta: float
    seconds: float
    """Wall-clock time of the iteration; NaN in a record read from a model file."""

    def to_dict(self) -> dict[str, Any]:
        """Every field, JSON-ready: a NaN float is ``None``."""
        return {name: _nan_to_none(getattr(self, name)) for name in RECORD_FIELDS}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "IterationRecord":
        """The record of :meth:`to_dict`'s mapping; ``None`` floats and a missing ``seconds``
        (model files leave it out) are NaN. Values are taken as given (validate them first)."""
        values = {}
        for name, kind in RECORD_FIELDS.items():
            value = data.get(name) if name == "seconds" else data[name]
            values[name] = math.nan if value is None and kind is float else value
        return cls(**values)


RECORD_FIELDS: dict[str, type] = {
    field.name: {"int": int, "float": float, "bool": bool}[field.type]
    for field in dataclasses.fields(IterationRecord)
}
"""Field name -> its type (int, float or bool), in order."""


def _nan_to_none(value):
    return None if isinstance(value, float) and math.isnan(value) else value


@dataclasses.dataclass(frozen=True, eq=False)
class FittedState:
    """All a fitted learner knows, as one immutable record; replaced, never changed."""

    feature_set: str
    """The name of the feature set (:data:`learch.learn.features.FEATURE_SETS`)."""
    log_costmap: LogCostmap
    """The model ``S``: its step count, features per step and rounds."""
    history: tuple[IterationRecord, ...] = ()
    refine_active: bool = False
    """Refinement is on for the next iteration (``auto``: switched on by an earlier one)."""
    n_instances: int = 0
    """Training instances seen (0 for a model made from a log-costmap)."""

    @property
    def step_dim(self) -> int:
        return self.log_costmap.step_dim

    @property
    def rounds(self) -> tuple[Round, ...]:
        return self.log_costmap.rounds

    def after(self, record: IterationRecord, round_: Round | None,
              refine_active: bool) -> "FittedState":
        """The state after one more iteration (and its round, if it updated the model)."""
        costmap = self.log_costmap if round_ is None else self.log_costmap.with_round(round_)
        return dataclasses.replace(self, log_costmap=costmap, history=self.history + (record,),
                                   refine_active=refine_active)

    def prefix(self, n_rounds: int, n_records: int, refine_active: bool) -> "FittedState":
        """The state after the first ``n_records`` iterations (``n_rounds`` rounds)."""
        costmap = LogCostmap(self.log_costmap.n_steps, self.step_dim, self.rounds[:n_rounds])
        return dataclasses.replace(self, log_costmap=costmap, history=self.history[:n_records],
                                   refine_active=refine_active)


__all__ = [
    "LOSSES", "RECORD_FIELDS", "FittedState", "IterationRecord", "LogCostmap", "Round",
    "SharedStepScorer", "add_round", "make_adaboost", "replicate_round", "round_is_shared",
    "rounds_from_adaboost",
    "exact_unit_weights",
]
