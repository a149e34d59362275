"""The learners as scikit-learn estimators: clone, get/set_params, repr, validation at fit."""

from __future__ import annotations

import dataclasses
import re

import pytest
from sklearn.base import clone
from learch.learn.validation import InvalidParameterError

from learch.core.scenario import load_scenario
from learch.expert.demonstrator import Demonstrator
from learch.learn.baseline import BehaviourCloning
from learch.learn.learner import Learch
from learch.learn.model import FittedState


@pytest.fixture(scope="module")
def demos():
    scenario = load_scenario("complex")
    return [Demonstrator().demonstrate(scenario, seed=seed) for seed in range(2)]


@pytest.mark.parametrize("estimator", [
    Learch(n_steps=5), Learch(n_steps=2, feature_set="window+control", refine="never", random_state=None),
    BehaviourCloning(C=0.5), BehaviourCloning(feature_set="rays+control", random_state=3),
])
def test_clone_gives_an_unfitted_estimator_with_equal_params(estimator):
    copy = clone(estimator)
    assert type(copy) is type(estimator) and copy is not estimator
    assert copy.get_params() == estimator.get_params()


def test_clone_of_a_fitted_learner_is_unfitted(demos):
    model = Learch(n_steps=2, n_iter=1).fit(demos)
    copy = clone(model)
    assert model.is_fitted and not copy.is_fitted
    assert not hasattr(copy, "rounds_") and not hasattr(copy, "history_")
    assert copy.get_params() == model.get_params()


def test_repr_shows_the_changed_parameters():
    assert repr(Learch(n_steps=5)) == "Learch(n_steps=5)"
    assert repr(Learch()) == "Learch()"
    assert repr(Learch(n_steps=3, refine="always")) == "Learch(n_steps=3, refine='always')"
    assert repr(BehaviourCloning(C=0.5)) == "BehaviourCloning(C=0.5)"


def test_set_params_sets_and_refuses_unknown_names():
    model = Learch()
    assert model.set_params(n_steps=4, loss="zero_one") is model
    assert (model.n_steps, model.loss) == (4, "zero_one")
    with pytest.raises(ValueError, match=re.escape("Invalid parameter 'colour' for estimator Learch")):
        model.set_params(colour="red")
    baseline = BehaviourCloning().set_params(C=2.0)
    assert baseline.get_params()["C"] == 2.0


def test_params_are_the_constructor_arguments_in_order():
    assert list(Learch()._ordered_params()) == [
        "n_steps", "feature_set", "n_iter", "step_size", "n_stumps", "refine", "loss",
        "random_state", "refine_threshold", "step_schedule", "search", "cost", "safety",
        "train_safety"]
    assert set(Learch._parameter_constraints) == set(Learch().get_params())
    assert set(BehaviourCloning._parameter_constraints) == set(BehaviourCloning().get_params())


@pytest.mark.parametrize("estimator, message", [
    (Learch(n_stumps=0), r"The 'n_stumps' parameter of Learch must be an int in the range \[1, inf\)"),
    (Learch(refine_threshold=-0.1), r"The 'refine_threshold' parameter of Learch must be a float"),
    (BehaviourCloning(C=0), r"The 'C' parameter of BehaviourCloning must be a float in the range \(0\.0, inf\]"),
    (BehaviourCloning(random_state="x"), r"The 'random_state' parameter of BehaviourCloning must be"),
])
def test_an_invalid_parameter_raises_at_fit_not_at_construction(estimator, message, demos):
    with pytest.raises(InvalidParameterError, match=message):
        estimator.fit(demos)
    assert not hasattr(estimator, "coef_") and not hasattr(estimator, "state_")


def test_the_fitted_state_is_one_frozen_record(demos):
    model = Learch(n_steps=2, n_iter=3).fit(demos)
    state = model.state_
    assert isinstance(state, FittedState)
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.n_instances = 0  # type: ignore[misc]
    assert model.rounds_ == list(state.rounds) and model.history_ == list(state.history)
    assert (model.feature_set_, model.step_dim_, model.n_instances_, model.refine_active_) == \
        (state.feature_set, state.step_dim, state.n_instances, state.refine_active)
    assert model.model_ is state.log_costmap
    model.rounds_.clear()  # a copy: the fitted state does not change
    assert len(model.rounds_) == len(state.rounds) == 3
    model.partial_fit([], n_iter=1)
    assert model.state_ is not state and len(state.history) == 3 and len(model.history_) == 4
    with pytest.raises(AttributeError, match="model_: the model is not fitted"):
        Learch().model_  # noqa: B018


# ------------------------------------------------- scikit-learn's private checks, or ours

_VERDICTS = """
import json, sys
if sys.argv[1] == "fallback":  # as if a release had moved the private module: scikit-learn
    import sklearn.base, sklearn.ensemble, sklearn.linear_model, sklearn.tree  # loads, ours fails
    sys.modules["sklearn.utils._param_validation"] = None
from learch.learn import validation
from learch.learn.baseline import BehaviourCloning
from learch.learn.learner import Learch
probes = [0, 1, 2, 5, -1, 0.0, 0.4, 1.0, 1.5, -0.1, float("inf"), float("nan"), True, False,
          None, "x", "auto", "manhattan", "window+control", "sqrt", "shield", 2**40, [1]]
out = {"sklearn": validation.SKLEARN_CHECKS, "verdicts": []}
for estimator in (Learch, BehaviourCloning):
    for name, constraints in estimator._parameter_constraints.items():
        for value in probes:
            try:
                validation.validate_parameter_constraints(
                    {name: constraints}, {name: value}, caller_name=estimator.__name__)
                message = None
            except validation.InvalidParameterError as error:
                message = str(error)
            out["verdicts"].append([estimator.__name__, name, repr(value), message])
print(json.dumps(out))
"""


def _verdicts(mode: str) -> dict:
    import json
    import subprocess
    import sys

    result = subprocess.run([sys.executable, "-c", _VERDICTS, mode], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    return json.loads(result.stdout)


def test_the_fallback_checks_agree_with_scikit_learns():
    """Every constraint of both estimators probed with numbers, strings, booleans and None,
    with scikit-learn's private checks and with :mod:`learch.learn.param_checks` (a process
    where importing the private module fails): the same verdicts, and the same words (the
    ``random_state`` constraint's aside)."""
    theirs, ours = _verdicts("sklearn"), _verdicts("fallback")
    assert theirs["sklearn"] and not ours["sklearn"]
    assert len(theirs["verdicts"]) == len(ours["verdicts"]) == 23 * (
        len(Learch._parameter_constraints) + len(BehaviourCloning._parameter_constraints))
    refused = 0
    for mine, their in zip(ours["verdicts"], theirs["verdicts"]):
        assert mine[:3] == their[:3]
        assert (mine[3] is None) == (their[3] is None), (mine, their)
        if their[3] is not None:
            refused += 1
            if mine[1] != "random_state":
                assert mine[3] == their[3]
    assert refused > len(theirs["verdicts"]) // 2  # the probes do reach the refusals


def test_without_scikit_learns_private_module_a_bad_parameter_is_refused_at_fit(demos):
    """The fallback in use end to end: ``fit`` refuses ``n_stumps=0`` in scikit-learn's words."""
    import subprocess
    import sys

    code = ("import sys, sklearn.base, sklearn.ensemble, sklearn.linear_model, sklearn.tree\n"
            "sys.modules['sklearn.utils._param_validation'] = None\n"
            "from learch import Demonstrator, Learch, load_scenario\n"
            "demos = [Demonstrator().demonstrate(load_scenario('simple-static'), seed=0)]\n"
            "try:\n    Learch(n_stumps=0).fit(demos)\n"
            "except ValueError as error:\n    print(type(error).__name__, error)\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip() == ("InvalidParameterError The 'n_stumps' parameter of Learch "
                                     "must be an int in the range [1, inf). Got 0 instead.")
