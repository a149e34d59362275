"""A Gymnasium environment over learch-nav's worlds (the optional extra ``gym``; docs/gym.md).

Importing this package registers ``learch-nav/<scenario>-v0`` for every bundled scenario and
``learch-nav/Scenario-v0`` for any scenario file, so ``gymnasium.make("learch-nav/complex-v0")``
works; :func:`make_env` builds one from a name, a path or a
:class:`~learch.core.scenario.Scenario`. The environment (:class:`LearchNavEnv`) steps the pure
world model of :mod:`learch.core.world` (docs/design.md §1) and observes what the robot perceives
(docs/design.md §2, paper 3.5): actions are the scenario's commands, with a mask of the valid ones.
``gymnasium.make_vec`` builds :class:`LearchNavVectorEnv`, many copies stepped in NumPy arrays
(:mod:`learch.gym.vector`).
"""

from __future__ import annotations

try:
    import gymnasium  # noqa: F401
except ImportError as error:  # pragma: no cover - depends on the installed extras
    raise ImportError(
        "learch.gym needs gymnasium>=1.1: pip install 'learch-nav[gym]'"
    ) from error

from learch.gym.env import INVALID_ACTIONS, LearchNavEnv, Rewards, observation_space
from learch.gym.perception import WINDOW_CHANNELS, WINDOW_RADIUS, WINDOW_SIZE, Observer
from learch.gym.registration import (
    ENTRY_POINT, NAMESPACE, SCENARIO_ID, VECTOR_ENTRY_POINT, env_id, make_env, register_envs,
)
from learch.gym.vector import LearchNavVectorEnv, make_vector_env

register_envs()

__all__ = [
    "ENTRY_POINT", "INVALID_ACTIONS", "NAMESPACE", "SCENARIO_ID", "VECTOR_ENTRY_POINT",
    "WINDOW_CHANNELS", "WINDOW_RADIUS", "WINDOW_SIZE", "LearchNavEnv", "LearchNavVectorEnv",
    "Observer", "Rewards", "env_id", "make_env", "make_vector_env", "observation_space",
    "register_envs",
]
