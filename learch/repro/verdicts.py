"""A graded claim of the paper, and the grading and wording every claim function shares.

:mod:`learch.repro.claims` and :mod:`learch.repro.behaviour_claims` return :class:`Claim`
records; :func:`grade` turns a claim's checks into its verdict.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

REPRODUCED, PARTLY, NOT_REPRODUCED = "reproduced", "partly reproduced", "not reproduced"
VERDICTS = (REPRODUCED, PARTLY, NOT_REPRODUCED)


@dataclasses.dataclass(frozen=True)
class Claim:
    """One claim of the paper and whether this run reproduces it."""

    key: str
    figure: str
    paper: str
    verdict: str
    evidence: str
    """One sentence with the numbers."""
    analysis: str = ""
    """Why it does not (fully) reproduce, from the numbers of the run; empty when it does."""


def grade(*checks: bool) -> str:
    """Every check holds: reproduced; some: partly; none: not reproduced."""
    if all(checks):
        return REPRODUCED
    return PARTLY if any(checks) else NOT_REPRODUCED


def mean(values: Sequence[float]) -> float:
    return sum(values) / len(values)


def count(n: int, word: str) -> str:
    """``1 mismatch``, ``3 mismatches``."""
    return f"{n} {word}" + ("" if n == 1 else "es" if word.endswith(("s", "h")) else "s")


def sentence(text: str) -> str:
    """``text`` with a capital first letter and a full stop."""
    return text[:1].upper() + text[1:] + "."
