"""Reading fields of user files (scenarios, demonstrations, models) with one-line errors.

A reader knows where it reads (``where``: a file name) and which :class:`UserError` subclass
it raises; every check names the field, e.g. ``complex.yaml: robot: cell [5, 0] is off the
map``. A value quoted in a message is cut to a few dozen characters
(:func:`learch.core.errors.short`).
"""

from __future__ import annotations

import math
from typing import Any

from learch.core.errors import UserError, short
from learch.core.world import Position


def _finite(value: int | float) -> bool:
    """A float that is not NaN or infinite, or an int that a float can hold."""
    try:
        return math.isfinite(value)
    except OverflowError:  # an int beyond the largest float
        return False


class FieldReader:
    """Type checks for one file; subclasses set :attr:`error`."""

    error: type[UserError] = UserError

    def __init__(self, where: str):
        self.where = where

    def fail(self, field: str | None, message: str) -> UserError:
        """The error to raise: ``<where>: <field>: <message>`` on one line."""
        return self.error(f"{self.where}: {field}: {message}" if field else f"{self.where}: {message}")

    def integer(self, value: Any, field: str, minimum: int | None = None,
                maximum: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(field, f"expected an integer, got {short(value)}")
        if minimum is not None and value < minimum:
            raise self.fail(field, f"must be at least {minimum}, got {short(value)}")
        if maximum is not None and value > maximum:
            raise self.fail(field, f"must be at most {maximum:,}, got {short(value)}")
        return int(value)

    def number(self, value: Any, field: str, allow_none: bool = False) -> float:
        """A finite number; ``None`` reads as NaN when ``allow_none``."""
        if value is None and allow_none:
            return math.nan
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not _finite(value):
            raise self.fail(field, f"expected a finite number, got {short(value)}")
        return float(value)

    def boolean(self, value: Any, field: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(field, f"expected true or false, got {short(value)}")
        return value

    def string(self, value: Any, field: str, max_length: int | None = None) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(field, f"expected a non-empty string, got {short(value)}")
        if max_length is not None and len(value) > max_length:
            raise self.fail(field, f"{len(value):,} characters, at most {max_length:,}")
        return value

    def cell(self, value: Any, field: str) -> Position:
        if (
            not isinstance(value, (list, tuple))
            or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, int) for v in value)
        ):
            raise self.fail(field, f"expected a cell [x, y] of two integers, got {short(value)}")
        return (int(value[0]), int(value[1]))
