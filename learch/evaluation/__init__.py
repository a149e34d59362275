"""Evaluation of a policy: rollouts and their per-episode figures (docs/design.md §5).

A policy is anything with ``act(world) -> str``. May import :mod:`learch.core` and
:mod:`learch.demos`; it never needs to know which learner made a policy.
"""

from learch.evaluation.episodes import (
    DEFAULT_STUCK_TICKS,
    Agreement,
    Episode,
    Summary,
    avoidable_collisions,
    evaluate,
    first_command_agreement,
    rollout_policy,
)

__all__ = [
    "DEFAULT_STUCK_TICKS", "Agreement", "Episode", "Summary", "avoidable_collisions", "evaluate",
    "first_command_agreement", "rollout_policy",
]
