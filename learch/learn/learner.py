"""The multi-step LEARCH learner (docs/design.md §3; paper Algorithm 1, sections 3.1, 3.3 and 3.5).

Shaped like scikit-learn's AdaBoost, and a ``sklearn.base.BaseEstimator``: :class:`Learch`
stores its parameters in ``__init__`` (``get_params``, ``set_params``, ``repr`` and
``sklearn.base.clone`` come from scikit-learn; :meth:`Learch.fit` validates the parameters
against ``_parameter_constraints``), ``fit`` clears earlier results and returns ``self``,
fitted attributes end in ``_`` (all read from one immutable record, ``state_``, a
:class:`learch.learn.model.FittedState`), and :meth:`Learch.staged_models` lets a caller watch
the model grow.

One iteration of Algorithm 1:

1. For every instance (a recorded world and the demonstrated commands ``t .. t+N-1``) find the
   loss-augmented argmin ``a* = argmin_a C(F(a)) - l(a, demo)`` (lines 5-6). Its sequence
   features are a **+1** example (raise the cost there), the demonstration's a **-1** example.
2. Refinement (line 9): drop the pairs whose two examples have identical features (``a*`` is
   the demonstration: same features, opposite labels). ``refine="never"``, ``"always"``, or
   ``"auto"``: on, and staying on, from the iteration after the classifier's training error
   exceeded ``refine_threshold`` (paper 3.1: 0.4) or AdaBoost refused the data set.
3. ``h_t`` (line 10) is ``sklearn.ensemble.AdaBoostClassifier`` (discrete SAMME) over depth-1
   decision trees; scikit-learn's binary decision function is ``sum_k w_k (+-2) / sum_k w_k``,
   so ``h_t = decision_function / 2``, in [-1, 1] (:func:`learch.learn.model.rounds_from_adaboost`). When no stump beats chance scikit-learn raises
   ``ValueError: ... worse than random``: the round is recorded with ``updated=False`` and
   ``auto`` refinement switches on. A refined data set with no pairs is no update either.
4. ``S_{t+1} = S_t + eta_t h_t`` (line 11). Step sizes: ``eta_t = step_size / sqrt(t)`` with
   ``step_schedule="sqrt"`` (default), ``eta_t = step_size`` with ``"constant"``; ``t`` counts
   iterations from 1 over ``fit`` and every later ``partial_fit``.

How the defaults were chosen (training data only, never the evaluation starts): 10 expert
demonstrations of ``complex`` (``Demonstrator("smooth", noise=0.1)``, seeds 1..10, from its
listed starts), 30 iterations, policies rolled out from 6 other free cells of ``complex``
(not its listed starts, not the reproduction's held-out test starts). Default feature set
(geodesic goal): ``sqrt`` succeeded from all 6 at N=1 and N=5 as ``constant`` did, with fewer
direction changes (21.3 vs 24.7 at N=1, 17.0 vs 18.7 at N=5). Adding ``turn`` cut N=5's to
14.8 but made N=1 fail from every cell (stuck), so the default feature set has no ``turn``.

Instances and their cached candidate graphs: :mod:`learch.learn.training_set`.

Errors (the paper's three, on the **first** command; :class:`IterationRecord`): the
classifier's training error on its data set; ``error_with_loss`` (``a*`` vs demonstration)
and ``error_without_loss`` (plain argmin vs demonstration; an instance whose set of argmin
first commands is not exactly the demonstrated command is one mismatch, so with ``S = 0``
every instance with two or more valid commands mismatches). Both are measured on the model
*after* the iteration's update, so ``history_[i]`` describes model ``i + 1`` of
:meth:`staged_models` and the last record the final model.

Acting is receding horizon: :meth:`Learch.act` returns the first command of
``argmin_a C(F(a))`` without loss; ties go to the lexicographically first sequence in
:data:`learch.core.world.COMMANDS` order, so a model without rounds takes the first valid command
of ``up, left, stop, right, down``. ``safety="shield"`` chooses among the candidates with
the fewest predicted collisions, ``"off"`` (the default) is the paper's plain argmin
(:mod:`learch.learn.acting`). The shield is not the default because on its own it freezes
the robot where a blocking agent never leaves (measured on ``complex``: N=5 success 1.0 with
collisions, 0.0 shielded; docs/results/RESULTS.md, "Beyond the paper").

Beyond the paper (docs/design.md §7): ``cost="shared"`` trains one per-step cost shared by the ``N``
steps instead of the step-indexed one (:mod:`learch.learn.boosting`); ``train_safety="filter"``
keeps each instance's searches during training to its fewest-collision candidates
(:mod:`learch.learn.training_set`).

**Order does not matter.** ``fit`` and ``partial_fit`` sort the demonstrations they are given
by content (:func:`learch.learn.ordering.canonical_order`) before anything else, so the same set
gives a bit-identical model whatever its order; the default feature set comes from the first
demonstration in that order.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import math
import time
from numbers import Integral, Real
from pathlib import Path
from typing import Callable, Iterable, Iterator, Sequence

import numpy as np
from sklearn.base import BaseEstimator

from learch.core.limits import MAX_ITERATIONS, MAX_STEP_SIZE, MAX_STUMPS
from learch.core.world import World
from learch.learn.acting import Plan, act_exhaustive, plan_from
from learch.learn.boosting import COSTS, boost, example_pairs
from learch.learn.features import FEATURE_SETS, Featurizer, default_feature_set
from learch.learn.graph import build_graph
from learch.learn.model import LOSSES, FittedState, IterationRecord, LogCostmap, Round
from learch.learn.model_file import (ModelError, misfit, model_data, read_document,
                                     write_model)
from learch.learn.model_limits import check_room, check_round
from learch.learn.ordering import canonical_order
from learch.learn.search import SAFETIES, best_first_command, exhaustive_search, search_graph
from learch.learn.training_set import TrainingSet, demonstration_instances
from learch.learn.validation import (StrictInterval, choices, members, parameter_problem,
                                     validate_parameter_constraints, validate_params)

REFINE_MODES = ("never", "always", "auto")
STEP_SCHEDULES = ("constant", "sqrt")
SEARCHES = ("fast", "exhaustive")
TRAIN_SAFETIES = ("off", "filter")

__all__ = ["COSTS", "IterationRecord", "Learch", "ModelError", "Plan", "REFINE_MODES", "SAFETIES",
           "STEP_SCHEDULES", "TRAIN_SAFETIES", "act_exhaustive"]


_N_ITER = [StrictInterval(Integral, 0, MAX_ITERATIONS, closed="both")]


class NoTrainingInstances(ValueError):
    """The demonstrations give no instance at this N (each too short and unfinished)."""


class Learch(BaseEstimator):
    """Multi-step LEARCH (paper Algorithm 1) with AdaBoost stumps and data-set refinement.

    Parameters (stored as given; :meth:`fit` validates them):

    ``n_steps`` N (1..5 in the paper); ``feature_set`` a name of
    :data:`learch.learn.features.FEATURE_SETS` (``None``: :func:`learch.learn.features.default_feature_set`
    of the first demonstration's scenario; the paper's own set is
    :data:`learch.learn.features.PAPER_FEATURE_SET`); ``n_iter`` iterations per ``fit``; ``step_size`` and ``step_schedule``
    (``constant`` or ``sqrt``); ``n_stumps`` AdaBoost estimators per round; ``refine``
    (``never``, ``always``, ``auto``) with ``refine_threshold``; ``loss`` (``manhattan``,
    ``zero_one``); ``random_state`` (each round's AdaBoost gets a seed derived from it and the
    iteration number); ``search`` (``fast`` or ``exhaustive``, the reference, for acting);
    ``cost`` (``indexed``, the paper's step-indexed cost, or ``shared``, one per-step cost
    shared by the steps); ``safety`` (``off``, the default: the paper's plain argmin;
    ``shield``: act on the cheapest candidate among the fewest-collision ones); ``train_safety``
    (``off``, the default, or ``filter``: the training searches keep to the fewest-collision
    candidates).

    Fitted attributes, all read from ``state_`` (a :class:`learch.learn.model.FittedState`,
    replaced as a whole, never changed): ``feature_set_``, ``step_dim_``, ``rounds_`` (list of
    :class:`learch.learn.model.Round`), ``history_`` (list of :class:`IterationRecord`),
    ``refine_active_``, ``n_instances_``, ``model_`` (the :class:`LogCostmap`).
    """

    _parameter_constraints: dict = {
        "n_steps": [StrictInterval(Integral, 1, None, closed="left")],
        "feature_set": [members(FEATURE_SETS, "another '+'-joined combination of feature groups"),
                        None],
        "n_iter": _N_ITER,
        "step_size": [StrictInterval(Real, 0, MAX_STEP_SIZE, closed="right")],
        "n_stumps": [StrictInterval(Integral, 1, MAX_STUMPS, closed="both")],
        "refine": [choices(REFINE_MODES)],
        "loss": [choices(LOSSES)],
        "random_state": [StrictInterval(Integral, None, None, closed="neither"), None],
        "refine_threshold": [StrictInterval(Real, 0, 1, closed="both")],
        "step_schedule": [choices(STEP_SCHEDULES)],
        "search": [choices(SEARCHES)],
        "cost": [choices(COSTS)],
        "safety": [choices(SAFETIES)],
        "train_safety": [choices(TRAIN_SAFETIES)],
    }

    def __init__(self, n_steps: int = 1, feature_set: str | None = None, n_iter: int = 30,
                 step_size: float = 1.0, n_stumps: int = 10, refine: str = "auto",
                 loss: str = "manhattan", random_state: int | None = 0,
                 refine_threshold: float = 0.4, step_schedule: str = "sqrt",
                 search: str = "fast", cost: str = "indexed", safety: str = "off",
                 train_safety: str = "off"):
        self.n_steps = n_steps
        self.feature_set = feature_set
        self.n_iter = n_iter
        self.step_size = step_size
        self.n_stumps = n_stumps
        self.refine = refine
        self.loss = loss
        self.random_state = random_state
        self.refine_threshold = refine_threshold
        self.step_schedule = step_schedule
        self.search = search
        self.cost = cost
        self.safety = safety
        self.train_safety = train_safety

    def _ordered_params(self) -> dict:
        """``get_params()`` in ``__init__`` order (the model file's order)."""
        params = self.get_params(deep=False)
        order = [name for name in inspect.signature(type(self).__init__).parameters if name != "self"]
        return {name: params[name] for name in order}

    # ---------------------------------------------------------------------------------------
    # Fitted state: one record, set in one place

    def _set_state(self, state: FittedState | None) -> None:
        """The one place the fitted state is set (``None``: unfitted)."""
        if state is None:
            self.__dict__.pop("state_", None)
        else:
            self.state_ = state

    def _state(self, attribute: str) -> FittedState:
        state = self.__dict__.get("state_")
        if state is None:
            raise AttributeError(f"{attribute}: the model is not fitted (call fit first)")
        return state

    @property
    def is_fitted(self) -> bool:
        return "state_" in self.__dict__

    def __sklearn_is_fitted__(self) -> bool:
        return self.is_fitted

    @property
    def feature_set_(self) -> str:
        return self._state("feature_set_").feature_set

    @property
    def step_dim_(self) -> int:
        return self._state("step_dim_").step_dim

    @property
    def rounds_(self) -> list[Round]:
        return list(self._state("rounds_").rounds)

    @property
    def history_(self) -> list[IterationRecord]:
        return list(self._state("history_").history)

    @property
    def refine_active_(self) -> bool:
        return self._state("refine_active_").refine_active

    @property
    def n_instances_(self) -> int:
        return self._state("n_instances_").n_instances

    @property
    def model_(self) -> LogCostmap:
        """The log-costmap ``S`` as plain data."""
        return self._state("model_").log_costmap

    _LAYER_CACHE_LIMIT = 100_000

    @property
    def _featurizers(self) -> dict:
        """Featurizers by (scenario, feature set): a cache, like the two below."""
        return self.__dict__.setdefault("_featurizer_cache", {})

    def _layer_cache(self, featurizer: Featurizer) -> dict:
        """Memo of future agent layers per featurizer (pure: keyed by the agents' state)."""
        caches = self.__dict__.setdefault("_layer_caches", {})
        cache = caches.setdefault(featurizer, {})
        if len(cache) > self._LAYER_CACHE_LIMIT:
            cache.clear()
        return cache

    def _featurizer(self, scenario) -> Featurizer:
        name = self.feature_set_ if self.is_fitted else (
            self.feature_set if self.feature_set is not None else default_feature_set(scenario))
        key = (scenario, name)
        featurizer = self._featurizers.get(key)
        if featurizer is None:
            featurizer = Featurizer(scenario, name)
            if self.is_fitted and featurizer.dim != self.step_dim_:
                raise ModelError(misfit(self, "step_dim", self.step_dim_, name, scenario,
                                        featurizer.dim))
            self._featurizers[key] = featurizer
        return featurizer

    def _reset(self) -> None:
        self._set_state(None)
        self._training: TrainingSet | None = None
        self._current = None
        self._featurizer_cache = {}
        self._layer_caches = {}

    def _initial_state(self, demos: Sequence) -> FittedState:
        first = demos[0].scenario
        feature_set = self.feature_set if self.feature_set is not None else default_feature_set(first)
        step_dim = Featurizer(first, feature_set).dim
        return FittedState(feature_set=feature_set, log_costmap=LogCostmap(self.n_steps, step_dim),
                           refine_active=self.refine == "always")

    @classmethod
    def from_costmap(cls, costmap: LogCostmap, feature_set: str, **params) -> "Learch":
        """A fitted model acting by a given log-costmap (e.g. a hand-made cost for tests)."""
        model = cls(n_steps=costmap.n_steps, feature_set=feature_set, **params)
        model._set_state(FittedState(feature_set=feature_set, log_costmap=costmap,
                                     refine_active=model.refine == "always"))
        return model

    # ---------------------------------------------------------------------------------------
    # Training

    def fit(self, demos: Iterable, callback: Callable[[IterationRecord], None] | None = None) -> "Learch":
        """Train from scratch on ``demos`` for ``n_iter`` iterations; returns ``self``."""
        validate_params(self)
        demos = self._check_demos(demos)
        self._reset()
        self._set_state(self._initial_state(demos))
        self._add_instances(demos)
        self._run(self.n_iter, callback)
        return self

    def partial_fit(self, new_demos: Iterable, n_iter: int | None = None,
                    callback: Callable[[IterationRecord], None] | None = None) -> "Learch":
        """Add the instances of ``new_demos`` and continue from the current log-costmap for
        ``n_iter`` iterations (default ``self.n_iter``); on an unfitted model, like ``fit``."""
        validate_params(self)
        demos = self._check_demos(new_demos, allow_empty=self.is_fitted)
        if n_iter is None:
            n_iter = self.n_iter
        validate_parameter_constraints({"n_iter": _N_ITER}, {"n_iter": n_iter},
                                       caller_name=f"{type(self).__name__}.partial_fit")
        if not self.is_fitted:
            self._set_state(self._initial_state(demos))
        self._add_instances(demos)
        self._run(n_iter, callback)
        return self

    @staticmethod
    def _check_demos(demos: Iterable, allow_empty: bool = False) -> list:
        """The demonstrations, checked, in canonical order (:mod:`learch.learn.ordering`)."""
        demos = list(demos)
        if not demos and not allow_empty:
            raise ValueError("no demonstrations given")
        for i, demo in enumerate(demos):
            if not hasattr(demo, "worlds") or not hasattr(demo, "commands"):
                raise ValueError(f"demos[{i}] is not a Demonstration: {type(demo).__name__}")
        return canonical_order(demos)

    def _add_instances(self, demos: Sequence) -> None:
        if not demos:
            return
        training = self.__dict__.get("_training")
        if training is None:
            path = self._featurizer(demos[0].scenario).path  # a path table is scenario-free
            training = self._training = TrainingSet(self.n_steps, self.step_dim_, self.loss, path,
                                                    self.train_safety)
        worlds, sequences = [], []
        for demo in demos:
            for world, commands in demonstration_instances(demo, self.n_steps):
                worlds.append(world)
                sequences.append(commands)

        def build(world: World):
            featurizer = self._featurizer(world.scenario)
            return build_graph(world, self.n_steps, featurizer, layer_cache=self._layer_cache(featurizer))

        state = self.state_
        training.add(worlds, sequences, state.rounds, build)
        self._set_state(dataclasses.replace(state, n_instances=training.n_instances))
        self._current = None

    def _eta(self, iteration: int) -> float:
        if self.step_schedule == "sqrt":
            return float(self.step_size) / math.sqrt(iteration)
        return float(self.step_size)

    def _seed(self, iteration: int) -> int | None:
        if self.random_state is None:
            return None
        return int(np.random.SeedSequence([int(self.random_state), iteration]).generate_state(1)[0])

    def _run(self, n_iter: int, callback) -> None:
        data = self.__dict__.get("_training")
        if data is None or data.n_instances == 0:
            if n_iter > 0:
                raise NoTrainingInstances(
                    f"no training instances: every demonstration is shorter than n_steps={self.n_steps} "
                    "and does not reach its last waypoint")
            return
        if self.__dict__.get("_current") is None:
            self._current = data.evaluate()
        for _ in range(n_iter):
            record, round_, refused = self._iteration(data)
            state = self.state_
            switch = self.refine == "auto" and (
                refused or (round_ is not None and record.classifier_error > self.refine_threshold))
            self._set_state(state.after(record, round_, state.refine_active or switch))
            if callback is not None:
                callback(record)

    def _iteration(self, data: TrainingSet) -> tuple[IterationRecord, Round | None, bool]:
        """One iteration of Algorithm 1 on the cached training set: (record, round or None,
        whether AdaBoost refused the data set)."""
        began = time.perf_counter()
        state = self.state_
        iteration = len(state.history) + 1
        eta = self._eta(iteration)
        check_room(state, self.n_stumps, self.cost)  # a model file's limits: stop before them
        a_star, _, _ = self._current
        refined = self.refine == "always" or (self.refine == "auto" and state.refine_active)
        positive, negative, weights = example_pairs(
            data.sequence_features(a_star), data.sequence_features(data.demo_row), self.n_steps,
            self.cost, refined, data.weights)
        round_, classifier_error, refused = boost(
            positive, negative, weights, n_stumps=self.n_stumps, seed=self._seed(iteration),
            eta=eta, n_steps=self.n_steps, cost=self.cost)
        if round_ is not None:
            check_round(state, round_)
            data.add_round(round_)
            self._current = data.evaluate()
        _, with_loss, without_loss = self._current
        n = data.n_instances
        mismatches_with = int(data.weights[with_loss].sum())  # each distinct instance by its count
        mismatches_without = int(data.weights[without_loss].sum())
        record = IterationRecord(
            iteration=iteration,
            classifier_error=classifier_error,
            error_with_loss=mismatches_with / n,
            error_without_loss=mismatches_without / n,
            mismatches_with_loss=mismatches_with,
            mismatches_without_loss=mismatches_without,
            refined=bool(refined),
            updated=round_ is not None,
            n_instances=n,
            n_pairs=int(weights.sum()),
            eta=eta,
            seconds=time.perf_counter() - began,
        )
        return record, round_, refused

    # ---------------------------------------------------------------------------------------
    # Acting

    def _costmap(self, scenario) -> tuple[LogCostmap, Featurizer]:
        featurizer = self._featurizer(scenario)
        if self.is_fitted:
            return self.model_, featurizer
        return LogCostmap(self.n_steps, featurizer.dim), featurizer

    def _safety(self, safety: str | None) -> str:
        safety = self.safety if safety is None else safety
        if safety not in SAFETIES:
            raise ValueError(f"unknown safety {safety!r} (choose from {', '.join(SAFETIES)})")
        return safety

    def act(self, world: World, safety: str | None = None) -> str:
        """The receding-horizon command: first command of ``argmin_a C(F(a))``, no loss, under
        ``safety`` (``None``: the model's ``safety``; :mod:`learch.learn.acting`)."""
        safety = self._safety(safety)
        if self.search == "exhaustive":
            return act_exhaustive(self, world, safety)
        model, featurizer = self._costmap(world.scenario)
        return best_first_command(world, model, featurizer, self._layer_cache(featurizer), safety)

    def plan(self, world: World, safety: str | None = None) -> Plan:
        """The chosen sequence and its cost, and every valid candidate with its cost and its
        predicted collisions (:class:`learch.learn.acting.Plan`)."""
        safety = self._safety(safety)
        model, featurizer = self._costmap(world.scenario)
        if self.search == "exhaustive":
            result = exhaustive_search(world, model, featurizer)
        else:
            graph = build_graph(world, model.n_steps, featurizer, self._layer_cache(featurizer))
            result = search_graph(graph, model)
        return plan_from(result, safety)

    def staged_models(self) -> Iterator["Learch"]:
        """The model after each iteration of ``history_`` (like ``staged_predict``)."""
        rounds = 0
        for i, record in enumerate(self.history_):
            rounds += bool(record.updated)
            yield self._snapshot(rounds, i + 1)

    def _snapshot(self, n_rounds: int, n_records: int) -> "Learch":
        copy = type(self)(**self.get_params(deep=False))
        state = self.state_
        copy._set_state(state.prefix(n_rounds, n_records,
                                     self._refine_active_after(state.history[:n_records])))
        copy._featurizer_cache = self._featurizers
        return copy

    def _refine_active_after(self, records: Sequence[IterationRecord]) -> bool:
        """Whether refinement is on after ``records`` (``auto``: a refusal or a high error)."""
        if self.refine != "auto":
            return self.refine == "always"
        return any((r.n_pairs > 0 and not r.updated) or
                   (r.updated and r.classifier_error > self.refine_threshold) for r in records)

    # ---------------------------------------------------------------------------------------
    # Persistence

    def save(self, path: str | Path) -> Path:
        """Write the model as JSON, atomically (see :mod:`learch.learn.model_file`)."""
        if not self.is_fitted:
            raise ModelError(f"{path}: cannot save an unfitted model (call fit first)")
        return write_model(path, self._ordered_params(), self.state_)

    @classmethod
    def load(cls, path: str | Path) -> "Learch":
        """Load a model saved by :meth:`save`; it acts exactly as the saved one. A parameter the
        file does not hold takes its default (files from before ``cost``, ``safety`` and
        ``train_safety``: ``indexed``, ``off``, ``off``)."""
        return cls.from_document(read_document(path), str(path))

    @classmethod
    def from_document(cls, doc, source: str) -> "Learch":
        """The model of a parsed model file (:func:`learch.learn.model_file.read_document`)
        named ``source``; :class:`ModelError` with one line for any problem."""
        data = model_data(doc, source, cls._get_param_names(),
                          functools.partial(parameter_problem, cls))
        model = cls(**data.params)
        model._set_state(data.state)
        model._source = source  # named by a message that the model does not fit a scenario
        return model
