"""Parameter constraints of the learners, in scikit-learn's validation terms.

:class:`learch.learn.learner.Learch` and :class:`learch.learn.baseline.BehaviourCloning` declare
``_parameter_constraints`` and call :func:`validate_params` in ``fit``, as scikit-learn's own
estimators do. This is the one module that imports scikit-learn's private
``sklearn.utils._param_validation``; should a release move it, :mod:`learch.learn.param_checks`
stands in with the same verdicts and wording (:data:`SKLEARN_CHECKS` says which is in use).
"""

from __future__ import annotations

from typing import Iterable

import numpy as np

try:
    from sklearn.utils._param_validation import (Interval, InvalidParameterError, StrOptions,
                                                 validate_parameter_constraints)
    SKLEARN_CHECKS = True
except ImportError:  # pragma: no cover - depends on the installed scikit-learn
    from learch.learn.param_checks import (Interval, InvalidParameterError, StrOptions,
                                           validate_parameter_constraints)
    SKLEARN_CHECKS = False


def validate_params(estimator) -> None:
    """Check ``estimator``'s parameters against its ``_parameter_constraints`` (scikit-learn's
    ``BaseEstimator._validate_params``, without relying on that private method)."""
    validate_parameter_constraints(estimator._parameter_constraints,
                                   estimator.get_params(deep=False),
                                   caller_name=type(estimator).__name__)


class StrictInterval(Interval):
    """scikit-learn's ``Interval`` refusing booleans (``True`` is not a step count)."""

    def is_satisfied_by(self, val):
        return not isinstance(val, (bool, np.bool_)) and super().is_satisfied_by(val)


def choices(values: Iterable[str]) -> StrOptions:
    """``StrOptions`` over ``values`` listed in their order (an ordered set: stable messages)."""
    return StrOptions(dict.fromkeys(values).keys())


class Members(StrOptions):
    """``StrOptions`` over a collection that decides membership itself (a feature set is any
    valid combination of groups, :data:`learch.learn.features.FEATURE_SETS`); the message lists
    the collection's documented values."""

    def __init__(self, collection, others: str):
        super().__init__(dict.fromkeys(collection).keys())
        self.collection = collection
        self.others = others

    def is_satisfied_by(self, val):
        return isinstance(val, str) and val in self.collection

    def __str__(self):
        return f"{super().__str__()} or {self.others}"


def members(collection, others: str = "another valid name") -> Members:
    """:class:`Members` of ``collection``; ``others`` says in the message what else is in it."""
    return Members(collection, others)


__all__ = ["Interval", "InvalidParameterError", "Members", "SKLEARN_CHECKS", "StrOptions",
           "StrictInterval", "choices", "members", "validate_parameter_constraints",
           "validate_params"]
