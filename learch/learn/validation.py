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


__all__ = ["StrictInterval", "choices"]
