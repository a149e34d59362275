"""The policies the page can drive with (docs/design.md §6, Compare and Correct; §7 beyond the paper):
a LEARCH model for N steps as trained or under the safety shield, the adaptive policy over two
trained horizons, the behaviour-cloning baseline, the scripted demonstrator.

A :class:`PolicyKey` is a :class:`learch.policies.PolicySpec` with the page's name for it:
its :attr:`~PolicyKey.label` is what the dropdowns show, and :meth:`PolicyKey.parse` looks a
dropdown's value up among the keys the page can offer (nothing is parsed from text).
:func:`learned_policy` builds the policy of a key from the trainer's published snapshots with
:func:`learch.policies.build`; two builds from the same snapshots compare equal, so an episode
can tell a new model from the one it drives.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Callable

from learch_app.errors import AppError
from learch.policies import MissingModel, PolicyKind, PolicySpec, act_with, build

SHIELD = "shield"
MAX_STEPS = 5
"""The largest N the page names (the paper's 1..5)."""
_TITLES = {PolicyKind.LEARCH: "LEARCH", PolicyKind.ADAPTIVE: "Adaptive",
           PolicyKind.BASELINE: "Behaviour cloning", PolicyKind.DEMONSTRATOR: "Demonstrator"}


@dataclasses.dataclass(frozen=True)
class PolicyKey(PolicySpec):
    """Which policy drives (a :class:`~learch.policies.PolicySpec`): a LEARCH model for ``n``
    steps (``safety`` ``None``: as trained; ``shield``: under the safety shield), the adaptive
    policy over the models for ``low`` and ``n``, the baseline or the demonstrator."""

    @property
    def label(self) -> str:
        """The name shown in the policy dropdowns (:meth:`parse` finds the key again)."""
        title = _TITLES[self.kind]
        if self.kind is PolicyKind.LEARCH:
            title += f" N={self.n}"
        elif self.kind is PolicyKind.ADAPTIVE:
            title += f" N={self.low}/{self.n}"
        return title + (" + shield" if self.safety == SHIELD else "")

    @classmethod
    def parse(cls, label: str) -> "PolicyKey":
        """The key the page names ``label`` (one of :func:`offered_keys`)."""
        key = _by_label().get(label)
        if key is None:
            raise AppError(f"unknown policy {label!r}")
        return key


def learch_key(n: int, safety: str | None = None) -> PolicyKey:
    return PolicyKey(PolicyKind.LEARCH, n, safety)


def adaptive_key(low: int, high: int) -> PolicyKey:
    """The adaptive policy under the shield with the rule chosen on validation data (the
    ``progress`` escape, :data:`learch.learn.adaptive.PROGRESS_PATIENCE`)."""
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


def offered_keys() -> list[PolicyKey]:
    """Every key the page can offer (N from 1 to :data:`MAX_STEPS`)."""
    steps = range(1, MAX_STEPS + 1)
    return (learned_keys(steps)[:-1]
            + [adaptive_key(low, high) for low in steps for high in steps if low < high]
            + [PolicyKey(PolicyKind.BASELINE), PolicyKey(PolicyKind.DEMONSTRATOR)])


@functools.lru_cache(maxsize=1)
def _by_label() -> dict[str, PolicyKey]:
    return {key.label: key for key in offered_keys()}


def learned_policy(key: PolicyKey, snapshot: Callable[[int], object]):
    """The policy of a learned ``key`` from ``snapshot(n)`` (the published model for N=n, or
    ``None``); ``None`` while one of its models has not been trained yet."""
    try:
        return build(key, models=snapshot)
    except MissingModel:
        return None


def base_model(policy, n: int | None = None):
    """The LEARCH model inside ``policy`` (for N=``n`` of an adaptive one; its high N by
    default), or ``policy`` itself."""
    models = getattr(policy, "models", None)
    if not models:
        return policy
    return models[max(models) if n is None else n]


def acting_horizon(policy, key: PolicyKey) -> int:
    """The N of the model that chose ``policy``'s last command (``key.n`` but for an adaptive
    policy, whose horizon changes tick by tick)."""
    last = getattr(policy, "last_n", None)
    return key.n if last is None else last


def command_of(policy, world, n: int) -> str:
    """The command the model for N=``n`` of ``policy`` chooses at ``world``, under the
    policy's safety (for an adaptive policy: that model alone, whatever the history)."""
    models = getattr(policy, "models", None)
    if not models:
        return policy.act(world)
    return act_with(models[n], world, policy.safety)
