"""The policies the page can drive with (DESIGN §6, Compare and Correct; §7 beyond the paper):
a LEARCH model for N steps as trained (the paper's plain argmin) or under the safety shield,
the adaptive policy over two trained horizons, the behaviour-cloning baseline, the scripted
demonstrator.

A :class:`PolicyKey` names one; its :attr:`~PolicyKey.label` is what the dropdowns show and
:meth:`PolicyKey.parse` reads it back. :func:`learned_policy` builds the policy of a key from
the trainer's published snapshots; two builds from the same snapshots compare equal, so an
episode can tell a new model from the one it drives.
"""

from __future__ import annotations

import dataclasses
import enum
import re
from typing import Callable, Mapping

from app.errors import AppError
from learch.learn.adaptive import PROGRESS_PATIENCE, AdaptivePolicy

SHIELD = "shield"
OFF = "off"


class PolicyKind(enum.Enum):
    LEARCH = "LEARCH"
    ADAPTIVE = "Adaptive"
    BASELINE = "Behaviour cloning"
    DEMONSTRATOR = "Demonstrator"


_LEARCH = re.compile(r"LEARCH N=([1-5])( \+ shield)?")
_ADAPTIVE = re.compile(r"Adaptive N=([1-5])/([1-5]) \+ shield")


@dataclasses.dataclass(frozen=True)
class PolicyKey:
    """Which policy drives: a LEARCH model for ``n`` steps (``safety`` ``off``: as trained;
    ``shield``: under the safety shield), the adaptive policy over the models for ``low`` and
    ``n`` steps, the baseline or the demonstrator."""

    kind: PolicyKind
    n: int | None = None
    safety: str = OFF
    low: int | None = None

    @property
    def label(self) -> str:
        """The name shown in the policy dropdowns (:meth:`parse` reads it back)."""
        if self.kind is PolicyKind.LEARCH:
            return f"LEARCH N={self.n}" + (" + shield" if self.safety == SHIELD else "")
        if self.kind is PolicyKind.ADAPTIVE:
            return f"Adaptive N={self.low}/{self.n} + shield"
        return self.kind.value

    @property
    def learned(self) -> bool:
        """A policy of trained LEARCH models (it plans, and can be corrected)."""
        return self.kind in (PolicyKind.LEARCH, PolicyKind.ADAPTIVE)

    @property
    def horizons(self) -> tuple[int, ...]:
        """The N of the LEARCH models this policy drives with (none for the others)."""
        if self.kind is PolicyKind.LEARCH:
            return (self.n,)
        if self.kind is PolicyKind.ADAPTIVE:
            return (self.low, self.n)
        return ()

    @classmethod
    def parse(cls, label: str) -> "PolicyKey":
        match = _LEARCH.fullmatch(label)
        if match:
            return cls(PolicyKind.LEARCH, int(match.group(1)),
                       SHIELD if match.group(2) else OFF)
        match = _ADAPTIVE.fullmatch(label)
        if match and int(match.group(1)) < int(match.group(2)):
            return adaptive_key(int(match.group(1)), int(match.group(2)))
        for kind in (PolicyKind.BASELINE, PolicyKind.DEMONSTRATOR):
            if label == kind.value:
                return cls(kind)
        raise AppError(f"unknown policy {label!r}")


def learch_key(n: int, safety: str = OFF) -> PolicyKey:
    return PolicyKey(PolicyKind.LEARCH, n, safety)


def adaptive_key(low: int, high: int) -> PolicyKey:
    return PolicyKey(PolicyKind.ADAPTIVE, high, SHIELD, low)


def learned_keys(steps) -> list[PolicyKey]:
    """The learned policies offered for the trained horizons ``steps``: each N as trained,
    each N under the shield, and the adaptive policy between the smallest and the largest N
    (when two or more are trained)."""
    steps = sorted(steps)
    keys = [learch_key(n) for n in steps] + [learch_key(n, SHIELD) for n in steps]
    if len(steps) >= 2:
        keys.append(adaptive_key(steps[0], steps[-1]))
    return keys


class Shielded:
    """A LEARCH model acting (and planning) under the safety shield (``learch.learn.acting``)."""

    name = "shield"

    def __init__(self, model):
        self.model = model

    def act(self, world) -> str:
        return self.model.act(world, safety=SHIELD)

    def plan(self, world):
        return self.model.plan(world, safety=SHIELD)

    def __eq__(self, other) -> bool:
        return type(other) is Shielded and other.model is self.model

    def __hash__(self) -> int:
        return hash(id(self.model))


class Adaptive(AdaptivePolicy):
    """:class:`learch.learn.adaptive.AdaptivePolicy` under the shield with the rule chosen on
    validation data (the ``progress`` escape after :data:`PROGRESS_PATIENCE` ticks without
    progress), and the plan it carries out next (for the page); equal to another built from
    the same models."""

    def __init__(self, models, low: int, high: int):
        super().__init__(models, low=low, high=high, patience=PROGRESS_PATIENCE,
                         safety=SHIELD, escape="progress")

    def plan(self, world):
        """The plan of the model that will act at ``world``; a commitment of the escape is
        drawn as the commands it will carry out."""
        n, committed = self.preview(world)
        plan = self.models[n].plan(world, safety=SHIELD)
        return dataclasses.replace(plan, commands=committed) if committed else plan

    def __eq__(self, other) -> bool:
        return (type(other) is Adaptive and (self.low, self.high) == (other.low, other.high)
                and all(self.models[n] is other.models[n] for n in (self.low, self.high)))

    def __hash__(self) -> int:
        return hash((self.low, self.high, id(self.models[self.high])))


def learned_policy(key: PolicyKey, snapshot: Callable[[int], object]):
    """The policy of a learned ``key`` from ``snapshot(n)`` (the published model for N=n, or
    ``None``); ``None`` while one of its models has not been trained yet."""
    models: Mapping[int, object] = {n: snapshot(n) for n in key.horizons}
    if any(model is None for model in models.values()):
        return None
    if key.kind is PolicyKind.ADAPTIVE:
        return Adaptive(models, low=key.low, high=key.n)
    model = models[key.n]
    return Shielded(model) if key.safety == SHIELD else model


def base_model(policy, n: int | None = None):
    """The LEARCH model inside ``policy`` (for N=``n`` of an adaptive one; its high N by
    default), or ``policy`` itself."""
    if isinstance(policy, Shielded):
        return policy.model
    if isinstance(policy, Adaptive):
        return policy.models[policy.high if n is None else n]
    return policy


def acting_horizon(policy, key: PolicyKey) -> int:
    """The N of the model that chose ``policy``'s last command (``key.n`` but for an adaptive
    policy, whose horizon changes tick by tick)."""
    if isinstance(policy, Adaptive) and policy.last_n is not None:
        return policy.last_n
    return key.n


def command_of(policy, world, n: int) -> str:
    """The command the model for N=``n`` of ``policy`` chooses at ``world``, under the
    policy's safety (for an adaptive policy: that model alone, whatever the history)."""
    if isinstance(policy, Adaptive):
        return policy.models[n].act(world, safety=SHIELD)
    return policy.act(world)
