"""learch-nav: multi-step Learning to Search for navigation among moving agents.

Yu & Wang, "Multi-Step Learning to Search for Dynamic Environment Navigation", JISE 30, 2014.

The library is layered, lowest first (``tests/test_layers.py`` checks it):

* :mod:`learch.core`: the world, scenarios, field checks, user errors, atomic writes;
* :mod:`learch.render` and :mod:`learch.demos`: pictures of a world; demonstration files;
* :mod:`learch.expert` and :mod:`learch.learn`: the scripted demonstrator; features, search and
  the learner;
* :mod:`learch.gym`: a Gymnasium environment per bundled world (the optional ``gym`` extra), and
  Minari datasets of demonstrations (the optional ``minari`` extra);
* :mod:`learch.evaluation`: rollouts and their figures;
* :mod:`learch.policies`: policies named by a ``PolicySpec`` and built in one place;
* :mod:`learch.parallel`: one runner for many units of work (serial, processes, a Dask cluster);
* :mod:`learch.teach`: the teacher in the loop: corrections, the robot asking for help, the
  headless teaching sessions (``learch-nav teach``);
* :mod:`learch.repro` and :mod:`learch.sweep`: the paper's experiments, figures and the
  benchmark; experiment grids;
* :mod:`learch.cli` and :mod:`learch.commands`: the ``learch-nav`` command.

It never imports viser: the browser app is the separate ``app`` package. The names below are
the package's face (``from learch import Learch``), loaded on first use.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.1.0"

_FACE = {
    "UserError": "learch.core.errors",
    "World": "learch.core.world",
    "COMMANDS": "learch.core.world",
    "initial_world": "learch.core.world",
    "step": "learch.core.world",
    "valid_commands": "learch.core.world",
    "rollout": "learch.core.world",
    "Scenario": "learch.core.scenario",
    "load_scenario": "learch.core.scenario",
    "parse_scenario": "learch.core.scenario",
    "bundled_names": "learch.core.scenario",
    "Demonstration": "learch.demos.files",
    "load_demonstration": "learch.demos.files",
    "load_folder": "learch.demos.files",
    "save_demonstration": "learch.demos.files",
    "Demonstrator": "learch.expert.demonstrator",
    "Learch": "learch.learn.learner",
    "AdaptivePolicy": "learch.learn.adaptive",
    "BehaviourCloning": "learch.learn.baseline",
    "evaluate": "learch.evaluation.episodes",
    "rollout_policy": "learch.evaluation.episodes",
    "render_world": "learch.render.image",
    "world_to_ascii": "learch.render.ascii",
}

__all__ = sorted(_FACE)


def __getattr__(name: str):
    """Import a face name's module on first use (keeps ``import learch.core`` light)."""
    module = _FACE.get(name)
    if module is None:
        raise AttributeError(f"module 'learch' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)


if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs only
    from learch.core.errors import UserError
    from learch.core.scenario import Scenario, bundled_names, load_scenario, parse_scenario
    from learch.core.world import COMMANDS, World, initial_world, rollout, step, valid_commands
    from learch.demos.files import Demonstration, load_demonstration, load_folder, save_demonstration
    from learch.evaluation.episodes import evaluate, rollout_policy
    from learch.expert.demonstrator import Demonstrator
    from learch.learn.adaptive import AdaptivePolicy
    from learch.learn.baseline import BehaviourCloning
    from learch.learn.learner import Learch
    from learch.render.ascii import world_to_ascii
    from learch.render.image import render_world
