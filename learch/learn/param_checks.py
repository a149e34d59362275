"""The parameter checks of the learners when scikit-learn's own are not importable.

:mod:`learch.learn.validation` takes ``Interval``, ``StrOptions``, ``InvalidParameterError`` and
``validate_parameter_constraints`` from ``sklearn.utils._param_validation``, a private module
that a scikit-learn release may move. Should the import fail, these stand in: the constraint
kinds the estimators use (an interval of a numeric type, string options, ``None`` and
``"random_state"``), the same verdicts and the same wording ("The 'n_stumps' parameter of Learch
must be an int in the range [1, inf). Got 0 instead."), which ``tests/test_estimators.py``
compares with scikit-learn's over every constraint of both estimators.
"""

from __future__ import annotations

from numbers import Integral, Real
import numpy as np


class InvalidParameterError(ValueError, TypeError):
    """A parameter outside its constraints (scikit-learn's class of the same name)."""


class Interval:
    """Numbers of ``type`` (``Integral`` or ``Real``) between ``left`` and ``right`` (``None``:
    unbounded); ``closed`` is ``left``, ``right``, ``both`` or ``neither``."""

    def __init__(self, type, left, right, *, closed: str):
        if closed not in ("left", "right", "both", "neither"):
            raise ValueError(f"closed must be left, right, both or neither, not {closed!r}")
        self.type, self.closed = type, closed
        cast = float if type is Real else (lambda v: v)
        self.left = None if left is None else cast(left)
        self.right = None if right is None else cast(right)

    def is_satisfied_by(self, val) -> bool:
        """As scikit-learn's: NaN is in no interval; a missing bound is an infinity, in the
        interval when that end is closed (``inf`` is in ``(0, inf]``, not in ``[0, inf)``)."""
        if not isinstance(val, self.type):
            return False
        if not isinstance(val, Integral) and np.isnan(val):
            return False
        left = -np.inf if self.left is None else self.left
        right = np.inf if self.right is None else self.right
        left_open = self.closed in ("right", "neither")
        right_open = self.closed in ("left", "neither")
        if val < left or (left_open and val == left):
            return False
        return not (val > right or (right_open and val == right))

    def __str__(self) -> str:
        kind = "an int" if self.type is Integral else "a float"
        opening = "[" if self.closed in ("left", "both") else "("
        closing = "]" if self.closed in ("right", "both") else ")"
        left = "-inf" if self.left is None else self.left
        right = "inf" if self.right is None else self.right
        return f"{kind} in the range {opening}{left}, {right}{closing}"


class StrOptions:
    """One of the strings ``options`` (a set, or the keys of a dict: their order kept)."""

    def __init__(self, options):
        self.options = options

    def is_satisfied_by(self, val) -> bool:
        return isinstance(val, str) and val in self.options

    def __str__(self) -> str:
        return "a str among {" + ", ".join(repr(option) for option in self.options) + "}"


def _satisfied(constraint, val) -> bool:
    if constraint is None:
        return val is None
    if constraint == "random_state":
        return (val is None or isinstance(val, np.random.RandomState)
                or (isinstance(val, Integral) and 0 <= val <= 2**32 - 1))
    return constraint.is_satisfied_by(val)


def _described(constraint) -> str:
    if constraint is None:
        return "None"
    if constraint == "random_state":
        return ("an int in the range [0, 4294967295], an instance of "
                "'numpy.random.mtrand.RandomState' or None")
    return str(constraint)


def validate_parameter_constraints(parameter_constraints: dict, params: dict,
                                   caller_name: str) -> None:
    """Raise :class:`InvalidParameterError` for the first of ``params`` that none of its
    constraints accepts (parameters without constraints pass)."""
    for name, value in params.items():
        if name not in parameter_constraints:
            continue
        constraints = parameter_constraints[name]
        if any(_satisfied(constraint, value) for constraint in constraints):
            continue
        words = [_described(constraint) for constraint in constraints]
        rule = words[0] if len(words) == 1 else f"{', '.join(words[:-1])} or {words[-1]}"
        raise InvalidParameterError(f"The {name!r} parameter of {caller_name} must be {rule}. "
                                    f"Got {value!r} instead.")

