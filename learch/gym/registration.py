"""Gymnasium ids for learch-nav's scenarios: one per bundled scenario, one for any file.

``learch-nav/<name>-v0`` is the bundled scenario ``<name>`` (``learch.core.scenario.bundled_names``);
``learch-nav/Scenario-v0`` takes the scenario as a keyword (a name, a path or a
:class:`~learch.core.scenario.Scenario`), which :func:`make_env` fills in. :func:`register_envs`
runs when :mod:`learch.gym` is imported and skips ids already registered, so importing or
calling it again neither warns nor raises.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import gymnasium

from learch.core.scenario import Scenario, bundled_names

logger = logging.getLogger(__name__)

NAMESPACE = "learch-nav"
VERSION = 0
ENTRY_POINT = "learch.gym.env:LearchNavEnv"
VECTOR_ENTRY_POINT = "learch.gym.vector:make_vector_env"
"""What ``gymnasium.make_vec`` builds: many copies in NumPy arrays (:mod:`learch.gym.vector`)."""
SCENARIO_ID = f"{NAMESPACE}/Scenario-v{VERSION}"
"""The id that takes any scenario: ``gymnasium.make(SCENARIO_ID, scenario="my.yaml")``."""


def env_id(name: str) -> str:
    """The id of the bundled scenario ``name``: ``learch-nav/<name>-v0``."""
    return f"{NAMESPACE}/{name}-v{VERSION}"


def register_envs() -> list[str]:
    """Register :data:`SCENARIO_ID` and every bundled scenario's id; return the bundled ids.

    Ids already in the registry are left alone (idempotent).
    """
    ids = []
    for name in bundled_names():
        ids.append(env_id(name))
        _register(env_id(name), {"scenario": name})
    _register(SCENARIO_ID, {})
    return ids


def _register(id_: str, kwargs: dict[str, Any]) -> None:
    if id_ in gymnasium.registry:
        return
    gymnasium.register(id=id_, entry_point=ENTRY_POINT, vector_entry_point=VECTOR_ENTRY_POINT,
                       kwargs=kwargs)
    logger.debug("registered %s", id_)


def make_env(scenario: str | Path | Scenario, **kwargs: Any) -> gymnasium.Env:
    """``gymnasium.make`` for any scenario: a bundled name, a path to a file or a Scenario.

    ``kwargs`` go to :class:`~learch.gym.env.LearchNavEnv` (``render_mode``, ``rewards``,
    ``invalid_action``) or to ``gymnasium.make`` (``max_episode_steps``, ...). The result is
    wrapped as ``gymnasium.make`` wraps; ``env.unwrapped`` is the :class:`LearchNavEnv`.
    A Scenario object passes through ``gymnasium.make``, which deep-copies keyword arguments:
    the environment's scenario is then ``env.unwrapped.scenario``, a copy of the one given.
    """
    if isinstance(scenario, Path):
        scenario = str(scenario)
    return gymnasium.make(SCENARIO_ID, scenario=scenario, **kwargs)


__all__ = ["ENTRY_POINT", "NAMESPACE", "SCENARIO_ID", "VECTOR_ENTRY_POINT", "env_id", "make_env",
           "register_envs"]
