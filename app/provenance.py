"""Which model version plays (docs/design.md §6, Compare and Correct): a policy snapshot's iterations,
the demonstrations its model had been given, and when it was trained.

Taken when a side takes its snapshot (:meth:`learch_app.store.AppState.policy`): the iterations from
the model itself (``Learch.history_``), the demonstrations from the trainer's status of that
model, the time from the model file the trainer wrote just before publishing that snapshot
(``<data>/models/<scenario>/learch-n<N>.json``, ``baseline.json``; see :mod:`learch_app.trainer`).
"""

from __future__ import annotations

import dataclasses
import logging
from typing import TYPE_CHECKING

from learch_app.policies import PolicyKey, PolicyKind, base_model, learch_key

if TYPE_CHECKING:  # pragma: no cover
    from learch_app.store import AppState

logger = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class Provenance:
    """What a side or the Correct tab shows of the model version it drives with."""

    key: PolicyKey
    iterations: int | None = None
    demonstrations: int | None = None
    trained: float | None = None
    """When the model file was written (seconds since the epoch), if known."""
    parts: tuple["Provenance", ...] = ()
    """For an adaptive policy: the provenance of each of its models, lowest N first."""


def model_file(state: "AppState", scenario: str, key: PolicyKey):
    """The file the trainer saves model ``key`` of ``scenario`` to (``None``: no file)."""
    folder = state.models_dir / scenario
    if key.kind is PolicyKind.LEARCH:
        return folder / f"learch-n{key.n}.json"
    if key.kind is PolicyKind.BASELINE:
        return folder / "baseline.json"
    return None


def _iterations(policy) -> int | None:
    history = getattr(policy, "history_", None)
    if history is not None:
        return len(history)
    iterations = getattr(policy, "iterations", None)  # stand-in learners of the tests
    return iterations if isinstance(iterations, int) else None


def provenance(state: "AppState", scenario: str, key: PolicyKey, policy) -> Provenance | None:
    """The provenance of ``policy`` (``None`` when there is no policy)."""
    if policy is None:
        return None
    if key.kind is PolicyKind.DEMONSTRATOR:
        return Provenance(key)
    if key.kind is PolicyKind.ADAPTIVE:
        return Provenance(key, parts=tuple(
            provenance(state, scenario, learch_key(n), base_model(policy, n))
            for n in key.horizons))
    policy = base_model(policy)
    demos = None
    if key.kind is PolicyKind.LEARCH and state.trainer is not None:
        demos = next((s.demonstrations for s in state.trainer.status(scenario) if s.n == key.n),
                     None)
    elif key.kind is PolicyKind.BASELINE:
        demos = len(state.entries(scenario))
    trained = None
    path = model_file(state, scenario, key)
    if path is not None:
        try:
            trained = path.stat().st_mtime
        except OSError:
            logger.debug("%s: no model file to date the snapshot by", path)
    iterations = _iterations(policy) if key.kind is PolicyKind.LEARCH else None
    return Provenance(key, iterations, demos, trained)
