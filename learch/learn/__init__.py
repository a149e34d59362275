"""The learner: features, the search over command sequences, the model as data, LEARCH, a baseline.

docs/design.md §2-3, paper Algorithm 1. May import :mod:`learch.core` and :mod:`learch.demos` (and numpy,
scikit-learn); never the demonstrator, the evaluation or the reproduction.
"""

from learch.learn.adaptive import AdaptivePolicy
from learch.learn.baseline import BehaviourCloning
from learch.learn.features import FEATURE_SETS, default_feature_set
from learch.learn.acting import Plan
from learch.learn.learner import Learch
from learch.learn.model import IterationRecord
from learch.learn.model_file import ModelError

__all__ = [
    "FEATURE_SETS", "AdaptivePolicy", "BehaviourCloning", "IterationRecord", "Learch", "ModelError",
    "Plan", "default_feature_set",
]
