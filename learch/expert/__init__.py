"""The scripted demonstrator: a space-time planner with the paper's styles (DESIGN §4).

Stands in for the human in tests, experiments and the app's default data. May import
:mod:`learch.core` and :mod:`learch.demos`; never the learner.
"""

from learch.expert.demonstrator import STYLES, Demonstrator, DemonstratorError

__all__ = ["STYLES", "Demonstrator", "DemonstratorError"]
