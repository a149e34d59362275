"""The model as data (docs/design.md §3): stump rounds from scikit-learn's AdaBoost, iteration records."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
import sklearn
from sklearn.ensemble import AdaBoostClassifier

from learch.learn.model import (
    FittedState,
    IterationRecord,
    LogCostmap,
    _samme_keywords,
    make_adaboost,
    rounds_from_adaboost,
)


@pytest.mark.parametrize("seed, n_stumps, dims", [(0, 10, 12), (1, 3, 40), (2, 25, 6), (3, 1, 5)])
def test_the_round_reproduces_adaboosts_decision_function(seed, n_stumps, dims):
    """On random data, ``S`` of the converted round is scikit-learn's own decision function / 2
    (the learner's AdaBoost is discrete SAMME, whose binary decision is a weighted vote)."""
    rng = np.random.default_rng(seed)
    X = rng.integers(-3, 4, size=(400, dims)).astype(np.float32)
    y = np.where(X[:, 0] - 0.7 * X[:, dims // 2] + rng.normal(0, 1.5, 400) > 0, 1, -1)
    ada = make_adaboost(n_stumps, random_state=seed).fit(X, y)
    round_ = rounds_from_adaboost(ada, eta=1.0)
    assert len(round_.feature) == len(ada.estimators_)
    X_test = rng.normal(0, 2, size=(300, dims)).astype(np.float32)
    for data in (X, X_test):
        decision = ada.decision_function(data)
        h = LogCostmap(1, dims, (round_,)).log_cost(data)
        np.testing.assert_allclose(h, decision / 2, rtol=0, atol=1e-12)
        assert np.array_equal(np.sign(h[h != 0]), np.sign(decision[h != 0]))
    assert math.isclose(float(round_.weight.sum()), 1.0)
    assert set(np.unique(round_.left)) <= {-1.0, 1.0} and set(np.unique(round_.right)) <= {-1.0, 1.0}


def test_adaboost_is_discrete_samme_on_this_scikit_learn():
    parameter = inspect.signature(AdaBoostClassifier.__init__).parameters.get("algorithm")
    keywords = _samme_keywords()
    if parameter is None or parameter.default in ("SAMME", "deprecated"):
        assert keywords == {}  # 1.6 and later: SAMME is the only algorithm
    else:
        assert keywords == {"algorithm": "SAMME"}  # before 1.6 the default was SAMME.R
    ada = make_adaboost(4, random_state=0)
    assert getattr(ada, "algorithm", "SAMME") in ("SAMME", "deprecated"), sklearn.__version__


def test_iteration_records_round_trip_through_their_dict():
    record = IterationRecord(iteration=3, classifier_error=math.nan, error_with_loss=0.25,
                             error_without_loss=0.5, mismatches_with_loss=1,
                             mismatches_without_loss=2, refined=True, updated=False,
                             n_instances=4, n_pairs=0, eta=0.5, seconds=0.01)
    data = record.to_dict()
    assert list(data) == [
        "iteration", "classifier_error", "error_with_loss", "error_without_loss",
        "mismatches_with_loss", "mismatches_without_loss", "refined", "updated",
        "n_instances", "n_pairs", "eta", "seconds"]
    assert data["classifier_error"] is None and data["seconds"] == 0.01
    back = IterationRecord.from_dict(data)
    assert math.isnan(back.classifier_error)
    assert {k: v for k, v in back.to_dict().items()} == data
    without_seconds = IterationRecord.from_dict({k: v for k, v in data.items() if k != "seconds"})
    assert math.isnan(without_seconds.seconds)
    with pytest.raises(KeyError, match="eta"):
        IterationRecord.from_dict({k: v for k, v in data.items() if k != "eta"})


def test_fitted_state_grows_by_replacement():
    rng = np.random.default_rng(0)
    X = rng.integers(-1, 2, size=(60, 4)).astype(np.float32)
    y = np.where(X[:, 1] > 0, 1, -1)
    round_ = rounds_from_adaboost(make_adaboost(3, 0).fit(X, y), eta=0.5)
    record = IterationRecord(1, 0.1, 0.2, 0.3, 1, 1, False, True, 10, 10, 0.5, 0.0)
    empty = FittedState("window", LogCostmap(2, 2))
    grown = empty.after(record, round_, refine_active=True)
    assert empty.rounds == () and empty.history == () and not empty.refine_active
    assert grown.rounds == (round_,) and grown.history == (record,) and grown.refine_active
    assert grown.log_costmap.n_steps == 2 and grown.step_dim == 2
    back = grown.prefix(0, 0, refine_active=False)
    assert back.rounds == () and back.history == () and back.feature_set == "window"
