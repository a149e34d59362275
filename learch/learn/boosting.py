"""One round of ``h_t`` from the iteration's example pairs (paper Algorithm 1, lines 9-10).

:func:`example_pairs` turns the loss-augmented argmins and the demonstrations into AdaBoost's
data set, for either cost (``Learch(cost=...)``):

* ``indexed`` (the paper's): one example per sequence, its ``N * d`` concatenated step
  features, so a stump tests one dimension of one step (a step-indexed cost). Refinement drops
  the pairs whose two sequences have identical features.
* ``shared`` (the original LEARCH form, docs/design.md §7): one example per *step*, ``d`` numbers; the
  ``N`` steps of ``a*`` are +1 examples, the demonstration's -1. Refinement drops the step
  pairs whose features are identical at the same step ``n`` (which drops every step of an
  identical sequence pair too). The round AdaBoost fits over the ``d`` step dimensions is then
  replicated over the ``N`` steps (:func:`learch.learn.model.replicate_round`): one cost per
  step, shared by every step, ``S(a) = sum_n s(phi_n(a))``. It is an ordinary round over the
  sequence feature, so the model file and the exhaustive search are those of the indexed cost.
  The fast paths know it by its form (:attr:`learch.learn.model.LogCostmap.step_shared`,
  :func:`learch.learn.model.round_is_shared`) and compute ``s`` once per distinct step
  (:class:`learch.learn.model.SharedStepScorer` when acting, one score cache for every step in
  :class:`learch.learn.training_set.TrainingSet`), with the same arithmetic: fast ==
  exhaustive holds bit for bit.

:func:`boost` fits scikit-learn's AdaBoost (:func:`learch.learn.model.make_adaboost`) and
converts it (:func:`learch.learn.model.rounds_from_adaboost`). Many pairs repeat (instances of
one state and one demonstrated sequence, and, for the shared cost, steps): AdaBoost gets each
distinct example once with its count as its sample weight (:func:`weighted_rows`), which is
AdaBoost on the repeated examples in exact arithmetic and a fraction of its cost.
"""

from __future__ import annotations

import math

import numpy as np

from learch.learn.model import Round, make_adaboost, replicate_round, rounds_from_adaboost
from learch.learn.training_set import distinct_rows

COSTS = ("indexed", "shared")
"""The forms of the cost: step-indexed (the paper's) or step-shared (:mod:`learch.learn.boosting`)."""
_WORSE_THAN_RANDOM = "worse than random"


def example_pairs(positive: np.ndarray, negative: np.ndarray, n_steps: int, cost: str,
                  refined: bool, weights: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """AdaBoost's (+1 rows, -1 rows, pair weights) from sequence features (P, N * d) of ``a*``
    and of the demonstrations, for ``cost`` (see the module docstring), refined or not.
    ``weights`` (P,) counts the instances each pair stands for (1 each when ``None``); a step
    pair of the shared cost carries its sequence pair's weight."""
    weights = np.ones(len(positive), dtype=np.int64) if weights is None else np.asarray(weights)
    if cost == "shared":
        d = positive.shape[1] // n_steps
        positive = positive.reshape(-1, d)
        negative = negative.reshape(-1, d)
        weights = np.repeat(weights, n_steps)
    elif cost != "indexed":
        raise ValueError(f"unknown cost {cost!r} (choose from {', '.join(COSTS)})")
    if refined:
        keep = ~np.all(positive == negative, axis=1)
        positive, negative, weights = positive[keep], negative[keep], weights[keep]
    return positive, negative, weights


def weighted_rows(positive: np.ndarray, negative: np.ndarray,
                  weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(X, y, sample_weight)``: each distinct (row, label) of the pairs once, its weight the
    summed weights of its copies (integers, so the sums are exact). AdaBoost on these is
    AdaBoost on the pairs with every copy repeated, in exact arithmetic: the same weighted
    impurities, errors and votes. In floating point the sums run in another order, so the
    rounds agree to within rounding (``tests/test_weighted_rows.py``)."""
    X = np.concatenate([positive, negative])
    labels = np.concatenate([np.ones(len(positive)), -np.ones(len(negative))])
    rows, inverse = distinct_rows(np.concatenate([X, labels[:, None].astype(X.dtype)], axis=1))
    sample_weight = np.bincount(inverse, weights=np.concatenate([weights, weights]).astype(np.float64),
                                minlength=len(rows))
    return rows[:, :-1].astype(np.float32), rows[:, -1].astype(np.int64), sample_weight


def boost(positive: np.ndarray, negative: np.ndarray, weights: np.ndarray | None = None, *,
          n_stumps: int, seed: int | None, eta: float, n_steps: int, cost: str,
          distinct: bool = True) -> tuple[Round | None, float, bool]:
    """``eta * h_t`` from AdaBoost on the weighted pairs: (round or None, training error,
    refused). The pairs go to AdaBoost as :func:`weighted_rows` (``distinct=False``: every
    pair repeated by its weight, the reference the distinct rows are tested against).

    No pairs, or no stump better than chance (scikit-learn's "worse than random"), is no round.
    """
    n_pairs = len(positive)
    if n_pairs == 0:
        return None, math.nan, False
    weights = np.ones(n_pairs, dtype=np.int64) if weights is None else np.asarray(weights)
    if distinct:
        X, y, sample_weight = weighted_rows(positive, negative, weights)
    else:
        X = np.concatenate([np.repeat(positive, weights, axis=0),
                            np.repeat(negative, weights, axis=0)]).astype(np.float32)
        total = int(weights.sum())
        y = np.concatenate([np.ones(total, dtype=np.int64), -np.ones(total, dtype=np.int64)])
        sample_weight = np.ones(len(X))
    ada = make_adaboost(n_stumps, seed)
    try:
        ada.fit(X, y, sample_weight=sample_weight)
    except ValueError as error:
        if _WORSE_THAN_RANDOM not in str(error):
            raise
        return None, math.nan, True
    wrong = ada.predict(X) != y
    classifier_error = float(sample_weight[wrong].sum() / sample_weight.sum())
    round_ = rounds_from_adaboost(ada, eta)
    if cost == "shared":
        round_ = replicate_round(round_, n_steps, X.shape[1])
    return round_, classifier_error, False


__all__ = ["COSTS", "boost", "example_pairs", "weighted_rows"]
