"""The policies the page can drive with: a LEARCH model for N steps, the behaviour-cloning
baseline, the scripted demonstrator (DESIGN §6, Compare and Correct)."""

from __future__ import annotations

import dataclasses
import enum
import re

from app.errors import AppError


class PolicyKind(enum.Enum):
    LEARCH = "LEARCH"
    BASELINE = "Behaviour cloning"
    DEMONSTRATOR = "Demonstrator"


@dataclasses.dataclass(frozen=True)
class PolicyKey:
    """Which policy drives: a LEARCH model for ``n`` steps, the baseline or the demonstrator."""

    kind: PolicyKind
    n: int | None = None

    @property
    def label(self) -> str:
        """The name shown in the policy dropdowns (:meth:`parse` reads it back)."""
        if self.kind is PolicyKind.LEARCH:
            return f"LEARCH N={self.n}"
        return self.kind.value

    @classmethod
    def parse(cls, label: str) -> "PolicyKey":
        match = re.fullmatch(r"LEARCH N=([1-5])", label)
        if match:
            return cls(PolicyKind.LEARCH, int(match.group(1)))
        for kind in (PolicyKind.BASELINE, PolicyKind.DEMONSTRATOR):
            if label == kind.value:
                return cls(kind)
        raise AppError(f"unknown policy {label!r}")


def learch_key(n: int) -> PolicyKey:
    return PolicyKey(PolicyKind.LEARCH, n)
