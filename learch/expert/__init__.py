"""The scripted demonstrator: a space-time planner with the paper's styles (docs/design.md §4).

Stands in for the human in tests, experiments and the app's default data. May import
:mod:`learch.core` and :mod:`learch.demos`; never the learner. Modules: ``costs`` (styles, the
cost of one tick), ``spacetime`` (the space-time dynamic programme over the states a plan
needs, and the agents' tracks), ``tables`` (per-scenario tables, bounds, the read-out of a
plan), ``forward`` (the forward search over the agents' tracks on big worlds), ``astar`` (the
search over worlds when agents yield), ``demonstrator`` (:class:`Demonstrator`).
"""

from learch.expert.demonstrator import STYLES, Demonstrator, DemonstratorError

__all__ = ["STYLES", "Demonstrator", "DemonstratorError"]
