"""Behaviour cloning: the supervised baseline LEARCH is compared with (issue 3, item 7).

It sees exactly what LEARCH sees for one step: for each valid command ``c`` of a world, the
step features ``phi(world, c, step(world, c))`` (docs/design.md §2) of the model's feature set. A
scikit-learn logistic regression learns to score such (world, command) pairs, label 1 for the
demonstrated command and 0 for every other valid command; the policy takes the highest score
among the valid commands, ties broken by :data:`learch.core.world.COMMANDS` order. Worlds with one
valid command teach nothing and are skipped. It has no look-ahead: it is the N = 1 supervised
counterpart of a LEARCH policy, with no search and no cost function.

Persistence (no pickle): a linear model *is* its numbers. The file is JSON holding the
standardisation (mean, scale), the coefficients and the intercept; scores are always computed
by this module with numpy from those arrays, so a loaded model acts exactly as the saved one
(JSON round-trips float64 exactly).
"""

from __future__ import annotations

import json
from numbers import Real
from pathlib import Path
from typing import Iterable

import numpy as np
from sklearn.base import BaseEstimator

from learch.core.errors import UserError, short
from learch.core.fields import FieldReader
from learch.core.fileio import write_atomic
from learch.core.limits import MAX_COUNT, MAX_STEP_DIM
from learch.core.world import World, step, valid_commands
from learch.learn.features import FEATURE_SETS, Featurizer, default_feature_set
from learch.learn.model_file import misfit
from learch.learn.ordering import canonical_order
from learch.learn.validation import Interval, members, validate_params

FORMAT = "learch-nav/behaviour-cloning"
VERSION = 1

MAX_VALUE = 1e12
"""Largest ``|mean|``, ``|coef|``, ``|intercept|``, ``scale`` and ``C`` of a file; ``scale``
is at least ``1 / MAX_VALUE``. With at most ``MAX_STEP_DIM`` features of magnitude up to
``1e6`` (they are at most 10), every score is below ``1e3 * 1e12 * 2e12 * 1e12 = 2e39``:
finite, whatever the numbers."""


class BaselineError(UserError):
    """A baseline model file that cannot be used; one line naming the file and the field."""


class BehaviourCloning(BaseEstimator):
    """Behaviour cloning over the step features; a policy with ``act(world) -> str``.

    A ``sklearn.base.BaseEstimator``. Parameters (stored in ``__init__``, validated by
    :meth:`fit`): ``feature_set`` (a name of :data:`learch.learn.features.FEATURE_SETS`;
    ``None`` = the default of the demonstrations' scenario), ``C`` (inverse L2
    regularisation), ``random_state``.
    Fitted attributes: ``feature_set_``, ``mean_``, ``scale_``, ``coef_``, ``intercept_``,
    ``n_examples_`` (states used), ``training_agreement_`` (first-command agreement on them).
    """

    name = "behaviour-cloning"

    _parameter_constraints: dict = {
        "feature_set": [members(FEATURE_SETS, "another '+'-joined combination of feature groups"),
                        None],
        "C": [Interval(Real, 0, MAX_VALUE, closed="right")],
        "random_state": ["random_state"],
    }

    def __init__(self, feature_set: str | None = None, C: float = 1.0, random_state: int = 0):
        self.feature_set = feature_set
        self.C = C
        self.random_state = random_state

    def _features(self, world: World, command: str, feature_set: str) -> np.ndarray:
        """phi(world, command, step(world, command)) as float64 (docs/design.md §2)."""
        scenario = world.scenario
        featurizers = self.__dict__.setdefault("_featurizers", {})
        cached = featurizers.get(id(scenario))
        if cached is None or cached[0] is not scenario or cached[1].feature_set != feature_set:
            cached = (scenario, Featurizer(scenario, feature_set))
            featurizers[id(scenario)] = cached
        return np.asarray(cached[1].phi(world, command, step(world, command)), dtype=float)

    # ---------------------------------------------------------------------------------------

    def fit(self, demos: Iterable) -> "BehaviourCloning":
        """Learn from demonstrations (their demonstrated stretch); returns ``self``."""
        from sklearn.linear_model import LogisticRegression

        validate_params(self)
        demos = canonical_order(demos)  # the same set gives the same model, whatever its order
        if not demos:
            raise ValueError("no demonstrations to learn from")
        feature_set = self.feature_set
        if feature_set is None:
            feature_set = default_feature_set(demos[0].scenario)
        rows: list[np.ndarray] = []
        labels: list[int] = []
        groups: list[int] = []
        states = 0
        for demo in demos:
            worlds = demo.worlds()
            for t in range(demo.instances_from, len(demo.commands)):
                world = worlds[t]
                if world.done:
                    break
                valid = valid_commands(world)
                if len(valid) < 2:
                    continue
                for command in valid:
                    rows.append(self._features(world, command, feature_set))
                    labels.append(int(command == demo.commands[t]))
                    groups.append(states)
                states += 1
        if not states:
            raise ValueError("the demonstrations hold no world with a choice of commands")
        X = np.vstack(rows)
        y = np.asarray(labels)
        mean = X.mean(axis=0)
        scale = X.std(axis=0)
        scale[scale == 0] = 1.0
        classifier = LogisticRegression(C=self.C, max_iter=5000, random_state=self.random_state)
        classifier.fit((X - mean) / scale, y)
        self.feature_set_ = feature_set
        self.mean_ = mean
        self.scale_ = scale
        self.coef_ = np.asarray(classifier.coef_[0], dtype=float)
        self.intercept_ = float(classifier.intercept_[0])
        self.n_examples_ = states
        scores = self._score_rows(X)
        groups_arr = np.asarray(groups)
        agreed = 0
        for g in range(states):
            members = np.flatnonzero(groups_arr == g)
            agreed += int(y[members[int(np.argmax(scores[members]))]] == 1)
        self.training_agreement_ = agreed / states
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "coef_"):
            raise RuntimeError("BehaviourCloning is not fitted: call fit(demos) or load(path)")

    def _score_rows(self, X: np.ndarray) -> np.ndarray:
        return ((X - self.mean_) / self.scale_) @ self.coef_ + self.intercept_

    def scores(self, world: World) -> dict[str, float]:
        """The score of every valid command of ``world`` (higher is preferred)."""
        self._check_fitted()
        valid = valid_commands(world)
        X = np.vstack([self._features(world, c, self.feature_set_) for c in valid])
        if X.shape[1] != len(self.coef_):
            raise BaselineError(misfit(self, "coef", len(self.coef_), self.feature_set_,
                                       world.scenario, X.shape[1]))
        return dict(zip(valid, (float(s) for s in self._score_rows(X))))

    def act(self, world: World) -> str:
        """The best-scoring valid command; ties go to the first in ``COMMANDS`` order."""
        scores = self.scores(world)
        valid = list(scores)  # valid_commands order is COMMANDS order
        values = np.array([scores[c] for c in valid])
        return valid[int(np.argmax(values))]

    # ---------------------------------------------------------------------------------------

    def to_dict(self) -> dict:
        self._check_fitted()
        return {
            "format": FORMAT,
            "version": VERSION,
            "feature_set": self.feature_set_,
            "C": float(self.C),
            "random_state": self.random_state,
            "n_examples": self.n_examples_,
            "training_agreement": self.training_agreement_,
            "mean": self.mean_.tolist(),
            "scale": self.scale_.tolist(),
            "coef": self.coef_.tolist(),
            "intercept": self.intercept_,
        }

    def save(self, path: str | Path) -> Path:
        """Write the model as JSON, atomically; returns the path."""
        path = Path(path)
        text = json.dumps(self.to_dict(), indent=1)
        return write_atomic(path, text)

    @classmethod
    def load(cls, path: str | Path) -> "BehaviourCloning":
        """Read a file written by :meth:`save`; :class:`BaselineError` if it is not one (the
        bounded reading of every model file, :func:`learch.learn.model_file.read_document`)."""
        from learch.learn.model_file import read_document

        return cls.from_dict(read_document(path, BaselineError), source=str(path))

    @classmethod
    def from_dict(cls, data: object, source: str = "<memory>") -> "BehaviourCloning":
        """The model of a parsed file; every field checked (:class:`_Reader`)."""
        model = _Reader(source).model(cls, data)
        model._source = source  # named by a message that the model does not fit a scenario
        return model


_KEYS = ("format", "version", "feature_set", "C", "random_state", "n_examples",
         "training_agreement", "mean", "scale", "coef", "intercept")


class _Reader(FieldReader):
    error = BaselineError

    def get(self, data: dict, key: str):
        if key not in data:
            raise self.fail(key, "missing")
        return data[key]

    def bounded(self, data: dict, key: str, low: float, high: float) -> float:
        value = self.number(self.get(data, key), key)
        if not low <= value <= high:
            raise self.fail(key, f"{short(data[key])} is outside {low:g}..{high:g}")
        return value

    def vector(self, data: dict, key: str, low: float, high: float) -> np.ndarray:
        value = self.get(data, key)
        if not isinstance(value, list) or not value:
            raise self.fail(key, "expected a non-empty list of numbers")
        if len(value) > MAX_STEP_DIM:
            raise self.fail(key, f"{len(value):,} numbers, at most {MAX_STEP_DIM:,}")
        for i, v in enumerate(value):
            if not low <= self.number(v, f"{key}[{i}]") <= high:
                raise self.fail(f"{key}[{i}]", f"{short(v)} is outside {low:g}..{high:g}")
        return np.asarray(value, dtype=float)

    def model(self, cls: type, data: object) -> "BehaviourCloning":
        if not isinstance(data, dict):
            raise BaselineError(f"{self.where}: expected a JSON object at the top level")
        if data.get("format") != FORMAT:
            raise self.fail("format", f"expected {FORMAT!r}, got {short(data.get('format'))} "
                                      "(not a behaviour-cloning model file)")
        if data.get("version") != VERSION or isinstance(data.get("version"), bool):
            raise self.fail("version", f"unsupported version {short(data.get('version'))} "
                                       f"(expected {VERSION})")
        unknown = [key for key in data if key not in _KEYS]
        if unknown:
            raise self.fail(short(unknown[0], 40), f"unknown key (known: {', '.join(_KEYS)})")
        feature_set = data.get("feature_set")
        if not isinstance(feature_set, str) or feature_set not in FEATURE_SETS:
            raise self.fail("feature_set", f"unknown feature set {short(feature_set)}")
        mean = self.vector(data, "mean", -MAX_VALUE, MAX_VALUE)
        scale = self.vector(data, "scale", -MAX_VALUE, MAX_VALUE)
        coef = self.vector(data, "coef", -MAX_VALUE, MAX_VALUE)
        if not (len(mean) == len(scale) == len(coef)):
            raise self.fail("coef", f"lengths differ: mean {len(mean)}, scale {len(scale)}, coef {len(coef)}")
        low = np.flatnonzero(scale < 1 / MAX_VALUE)
        if len(low):
            raise self.fail(f"scale[{low[0]}]", f"expected a positive number of at least "
                                                f"{1 / MAX_VALUE:g}, got {short(data['scale'][low[0]])}")
        intercept = self.bounded(data, "intercept", -MAX_VALUE, MAX_VALUE)
        C = self.bounded(data, "C", 0, MAX_VALUE)
        if C == 0:
            raise self.fail("C", "expected a positive number, got 0")
        random_state = self.get(data, "random_state")
        if random_state is not None:
            random_state = self.integer(random_state, "random_state")
        n_examples = self.integer(self.get(data, "n_examples"), "n_examples", minimum=1,
                                  maximum=MAX_COUNT)
        agreement = self.bounded(data, "training_agreement", 0, 1)
        model = cls(feature_set=feature_set, C=C, random_state=random_state)
        model.feature_set_ = feature_set
        model.mean_, model.scale_, model.coef_ = mean, scale, coef
        model.intercept_ = float(intercept)
        model.n_examples_ = n_examples
        model.training_agreement_ = agreement
        return model


def is_baseline_file(data: object) -> bool:
    """Whether parsed JSON claims to be a behaviour-cloning model."""
    return isinstance(data, dict) and data.get("format") == FORMAT
