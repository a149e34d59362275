"""The limits of a model (:mod:`learch.core.limits`, "Model files") as checks on its data.

Two readers use them: the model file reader (:mod:`learch.learn.model_file`) refuses a file
beyond one, and training (:class:`learch.learn.learner.Learch`) stops before it would make a
model beyond one, so every model training makes loads again.

The log-cost bound. A model's cost is ``C = exp(S)``; float64 overflows past ``exp(709.78)``
and ``inf - inf`` then makes the search's costs NaN. :func:`log_cost_range` is the exact range
of ``S`` over every real feature vector (each step's stumps on one feature form a step
function of that feature; the range of a sum of independent terms is the sum of their
ranges), so a model within ``+-MAX_LOG_COST`` cannot overflow whatever the features.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from learch.core.errors import UserError
from learch.core.limits import MAX_ITERATIONS, MAX_LOG_COST, MAX_TOTAL_STUMPS
from learch.learn.model import FittedState, Round


class ModelLimitReached(UserError):
    """Training would make a model beyond a model file's limits; the model so far is kept."""


def stumps_per_round(n_stumps: int, n_steps: int, cost: str) -> int:
    """The most stumps one round of training holds: ``n_stumps`` per step for the step-shared
    cost (:func:`learch.learn.model.replicate_round`), ``n_stumps`` in all otherwise."""
    return int(n_stumps) * (int(n_steps) if cost == "shared" else 1)


def log_cost_range(rounds: Sequence[Round]) -> tuple[float, float]:
    """``(min, max)`` of ``S = sum_t eta_t h_t`` over all real feature vectors (NaN when a
    stump's value is not finite). Stumps are grouped by their feature index (one step, one
    dimension); within a group, ``S`` changes by ``right - left`` as the feature passes a
    threshold, so its values are the prefix sums of those changes in threshold order, taken
    after every stump of a threshold."""
    if not rounds or not sum(len(r.feature) for r in rounds):
        return 0.0, 0.0
    with np.errstate(over="ignore", invalid="ignore"):
        feature = np.concatenate([r.feature for r in rounds])
        threshold = np.concatenate([r.threshold for r in rounds])
        left = np.concatenate([r.value_left for r in rounds])
        right = np.concatenate([r.value_right for r in rounds])
        order = np.lexsort((threshold, feature))
        feature, threshold, delta = feature[order], threshold[order], (right - left)[order]
        new_group = np.r_[True, feature[1:] != feature[:-1]]
        starts = np.flatnonzero(new_group)
        sizes = np.diff(np.r_[starts, len(feature)])
        total = np.cumsum(delta)
        prefix = total - np.repeat((total - delta)[starts], sizes)
        tie_end = np.r_[new_group[1:] | (threshold[1:] != threshold[:-1]), True]
        high = np.maximum.reduceat(np.where(tie_end, prefix, -np.inf), starts)
        low = np.minimum.reduceat(np.where(tie_end, prefix, np.inf), starts)
        base = float(np.sum(left))
        return base + float(np.minimum(low, 0.0).sum()), base + float(np.maximum(high, 0.0).sum())


def log_cost_problem(rounds: Sequence[Round]) -> str | None:
    """Why ``rounds`` could overflow the cost, or ``None`` when ``|S| <= MAX_LOG_COST``."""
    low, high = log_cost_range(rounds)
    if np.isfinite(low) and np.isfinite(high) and max(-low, high) <= MAX_LOG_COST:
        return None
    reach = "+-inf" if not (np.isfinite(low) and np.isfinite(high)) else f"{low:.4g}..{high:.4g}"
    return (f"the log-cost S can reach {reach} for some features, beyond +-{MAX_LOG_COST:g} "
            "(its cost exp(S) would overflow)")


def check_room(state: FittedState, n_stumps: int, cost: str) -> None:
    """Refuse one more iteration when the model would pass :data:`MAX_ITERATIONS` iterations
    or :data:`MAX_TOTAL_STUMPS` stumps (the limits of a model file)."""
    if len(state.history) >= MAX_ITERATIONS:
        raise ModelLimitReached(f"the model has {MAX_ITERATIONS:,} iterations, the most a model "
                                "file holds: training stops here")
    held = sum(len(r.feature) for r in state.rounds)
    more = stumps_per_round(n_stumps, state.log_costmap.n_steps, cost)
    if held + more > MAX_TOTAL_STUMPS:
        raise ModelLimitReached(f"the model holds {held:,} stumps; one more round of up to "
                                f"{more:,} would pass {MAX_TOTAL_STUMPS:,}, the most a model "
                                "file holds: training stops here")


def check_round(state: FittedState, round_: Round) -> None:
    """Refuse a round after which the model's costs could overflow."""
    problem = log_cost_problem(state.rounds + (round_,))
    if problem is not None:
        raise ModelLimitReached(f"after iteration {len(state.history) + 1}, {problem}: "
                                "training stops here (a smaller step_size keeps S smaller)")


__all__ = ["ModelLimitReached", "check_room", "check_round", "log_cost_problem",
           "log_cost_range", "stumps_per_round"]
