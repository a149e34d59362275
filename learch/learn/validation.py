"""Parameter constraints of the learners, in scikit-learn's validation terms.

:class:`learch.learn.learner.Learch` and :class:`learch.learn.baseline.BehaviourCloning` declare
``_parameter_constraints`` and call ``self._validate_params()`` in ``fit``, as scikit-learn's own
estimators do (``sklearn.utils._param_validation``); these two helpers fill the gaps.
"""

from __future__ import annotations

from typing import Iterable

import numpy as np
from sklearn.utils._param_validation import Interval, StrOptions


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


__all__ = ["Members", "StrictInterval", "choices", "members"]
