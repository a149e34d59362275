"""How a correction joins a model (docs/design.md §6 Correct, §8): one code path for the page's trainer
and the headless teaching loop, so the loop measures the product, not a copy of it.

A *correction* is a :class:`~learch.demos.record.Demonstration` with ``source="correction"``:
the episode from tick 0, ``instances_from`` the take-over tick, ``handback`` where the teacher
handed back (the model may have extended it to N commands). What happens to it:

* **Weight.** It joins training as :func:`copies` copies (``CorrectionSettings.weight``): the
  teacher pointed at one mistake, and a handful of instances among hundreds barely moves
  AdaBoost's stumps.
* **Goal.** The corrected model trains in batches of ``goal_batch`` iterations until the
  :class:`Goal` holds
  (:meth:`GoalState.after`), or ``goal_iter`` iterations have passed. The goal ``first``
  (the page's first rule) asks for the teacher's first command at the take-over world;
  ``stretch`` asks for the teacher's command at every world of the corrected stretch; ``fix``
  (the page's rule) asks that the model, replayed from the episode's start, no longer runs into
  the trouble it was heading for at the take-over (:class:`learch.teach.fix.FixTarget`, the
  check the page shows after the hand-back), and falls back to ``first`` when no trouble was
  ahead before the hand-back.
* **Roll-back.** With a ``validate`` function (:func:`retrain`), the retrained model is kept
  only if it does no worse there than the model before the correction (fewer successes or more
  avoidable collisions on training starts is worse); otherwise the correction is rolled back.
  With the ``fix`` goal the check runs each time the fix holds, and a worse model trains on
  while the goal's iterations last (:meth:`GoalState.retry`): the fix must hold without
  undoing the rest.
  :func:`validate_on` is that check on the training starts, start by start
  (:class:`Validation`); :meth:`Validation.broken` counts the starts a correction broke (the
  goal no longer reached, or more avoidable collisions there), what the page says
  ("this correction broke 2 training starts: rolled back").

:func:`retrain` runs the trainer's schedule synchronously: the new demonstrations join with the
first batch (``goal_batch`` iterations with a goal, else ``batch``); the budget is ``initial_iter`` for a new model and
``iter_per_demo`` per demonstration otherwise; a goal keeps adding batches while it does not
hold. ``learch_app.trainer`` runs the same steps (:func:`copies`, :func:`train_batch`,
:meth:`GoalState.after`) on its thread, one batch at a time.
"""

from __future__ import annotations

import copy
import dataclasses
import logging
import time
from typing import Callable, Sequence

logger = logging.getLogger(__name__)

GOALS = ("first", "stretch", "fix")


@dataclasses.dataclass(frozen=True)
class CorrectionSettings:
    """How corrections join a model; the page's defaults (``learch_app.slots.TrainSettings`` holds
    the same numbers for the trainer)."""

    weight: int = 25
    """A correction joins as this many copies of its demonstrated stretch."""
    goal_iter: int = 60
    """Iterations after which an unmet goal is given up."""
    batch: int = 10
    """Iterations between two saves of the model (the trainer's batch)."""
    goal_batch: int = 2
    """Iterations between two goal checks while a goal does not hold yet: the page waits for
    the goal, so it is checked often (each check is one ``act``)."""
    iter_per_demo: int = 10
    """Iterations each new demonstration adds to the budget."""
    initial_iter: int = 60
    """Iterations of a new model's first training."""
    goal: str = "fix"
    """``first``, ``stretch`` or ``fix`` (module docstring)."""
    rollback: bool = True
    """Roll a correction back when the caller's validation gets worse (:func:`retrain`); the
    page does (``learch_app.slots.TrainSettings.correction_rollback``)."""

    def __post_init__(self):
        if self.goal not in GOALS:
            raise ValueError(f"goal: expected one of {', '.join(GOALS)}, got {self.goal!r}")
        for name in ("weight", "batch", "goal_batch", "initial_iter"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name}: must be at least 1, got {getattr(self, name)}")


@dataclasses.dataclass(frozen=True)
class Goal:
    """What a correction asks of model ``n``: ``command`` in ``world`` (the take-over tick),
    with the ``stretch`` goal also each of ``commands`` in the matching ``worlds``, and with
    the ``fix`` goal that ``fix`` holds (``None``: no trouble was ahead, ``first`` instead)."""

    n: int
    world: object
    command: str
    worlds: tuple = ()
    commands: tuple[str, ...] = ()
    fix: object = None
    """A :class:`learch.teach.fix.FixTarget`, or ``None``."""

    def pairs(self, goal: str = "first") -> list[tuple[object, str]]:
        if goal == "stretch" and self.worlds:
            return list(zip(self.worlds, self.commands))
        return [(self.world, self.command)]


def correction_goal(demo, n: int, worlds: Sequence | None = None, trouble=None) -> Goal:
    """The goal of a correction record: the teacher's commands from the take-over tick to the
    hand-back (``worlds``: the episode's worlds, replayed if not given), and with ``trouble``
    (a :class:`learch.teach.fix.Trouble` the model was heading for) before the hand-back, so
    that the teacher drove through it, the ``fix`` target (trouble after the hand-back is not
    what the correction taught: the goal is then the teacher's first command)."""
    from learch.teach.fix import FixTarget

    worlds = demo.worlds() if worlds is None else worlds
    start = demo.instances_from
    end = len(demo.commands) if demo.handback is None else demo.handback
    fix = None
    if trouble is not None and trouble.tick < end:  # the teacher drove through it
        fix = FixTarget(demo.scenario, demo.start, start, trouble)
    return Goal(n, worlds[start], demo.commands[start], tuple(worlds[start:end]),
                tuple(demo.commands[start:end]), fix)


def _acts(model, world) -> str | None:
    try:
        return model.act(world)
    except Exception:  # a model that cannot act there cannot meet the goal
        logger.debug("model cannot act at a correction's world", exc_info=True)
        return None


def goal_holds(model, goal: Goal, mode: str = "first") -> bool:
    """Whether ``model`` meets ``goal``: takes the teacher's command(s), or with ``fix`` keeps
    clear of the trouble (module docstring)."""
    if mode == "fix" and goal.fix is not None:
        try:
            return goal.fix.holds(model)
        except Exception:  # a model that cannot drive there cannot meet the goal
            logger.warning("the model could not replay the correction's episode: its fix "
                           "goal counts as not held", exc_info=True)
            return False
    return all(_acts(model, world) == command for world, command in goal.pairs(mode))


@dataclasses.dataclass(frozen=True)
class GoalState:
    """A correction's goal in training: the ticket of the correction, iterations left (of
    ``limit``, the most it may take: ``left`` when not given)."""

    goal: Goal
    ticket: int
    left: int
    mode: str = "first"
    limit: int | None = None

    def __post_init__(self) -> None:
        if self.limit is None:
            object.__setattr__(self, "limit", self.left)

    @property
    def trained(self) -> int:
        """Iterations trained towards the goal so far."""
        return self.limit - self.left

    def after(self, model, iterations: int) -> "GoalState | None":
        """After a batch of ``iterations``: ``None`` once done (the goal holds or no
        iterations are left), else the state with fewer iterations left."""
        left = self.left - iterations
        if left <= 0 or goal_holds(model, self.goal, self.mode):
            return None
        return dataclasses.replace(self, left=left)

    def retry(self, iterations: int) -> "GoalState | None":
        """After a batch of ``iterations`` that ended the goal (:meth:`after` gave ``None``)
        with iterations still left, so because it held: the state to train on with, should the
        roll-back check find the model worse on the training starts (``fix`` goal only: its fix
        must hold *without undoing the rest*, module docstring); ``None`` otherwise."""
        left = self.left - iterations
        if left <= 0 or self.mode != "fix":
            return None
        return dataclasses.replace(self, left=left)


def copies(demo, weight: int) -> int:
    """How many copies of ``demo`` join training: ``weight`` for a correction, else 1."""
    return max(1, int(weight)) if demo.source == "correction" else 1


def weighted(demos: Sequence, weight: int) -> list:
    return [d for d in demos for _ in range(copies(d, weight))]


def train_batch(model, demos: Sequence, iterations: int, weight: int,
                callback: Callable | None = None):
    """One batch: ``demos`` (weighted) join ``model`` and it trains ``iterations`` more."""
    model.partial_fit(weighted(demos, weight), n_iter=iterations, callback=callback)
    return model


def fork(model):
    """A copy of a fitted model that trains on without changing ``model`` (its training set is
    copied; its pure caches are shared)."""
    twin = copy.copy(model)
    twin.__dict__ = dict(model.__dict__)
    if model.__dict__.get("_training") is not None:
        twin._training = copy.deepcopy(model._training)
    return twin


@dataclasses.dataclass(frozen=True)
class Retrained:
    """The outcome of :func:`retrain`."""

    model: object
    iterations: int
    seconds: float
    held: bool | None
    """Whether the goal held at the end (``None``: no goal)."""
    rolled_back: bool = False
    handback_seconds: float | None = None
    """From the start to the goal's end (it held or was given up): what the page waits for
    after a hand-back (``None``: no goal)."""
    handback_iterations: int | None = None
    """The iterations run by then."""


@dataclasses.dataclass(frozen=True)
class Validation:
    """A model driven from training starts: per start, whether it reached the last waypoint
    and its avoidable collisions."""

    runs: tuple[tuple[bool, int], ...]

    def score(self) -> tuple[int, int]:
        """(successes, minus avoidable collisions): larger is better (:func:`retrain`)."""
        return (sum(ok for ok, _ in self.runs), -sum(hits for _, hits in self.runs))

    def worse_than(self, before: "Validation") -> bool:
        """The roll-back rule: fewer successes, or as many and more avoidable collisions."""
        return self.score() < before.score()

    def broken(self, before: "Validation") -> int:
        """Starts where ``before`` reached the goal and this does not, or where this has more
        avoidable collisions."""
        return sum((ok0 and not ok1) or hits1 > hits0
                   for (ok0, hits0), (ok1, hits1) in zip(before.runs, self.runs))


def validate_on(policy, scenarios: Sequence, max_ticks: int | None = None) -> Validation:
    """``policy`` driven from every start of ``scenarios`` (the training starts; episodes cut at
    ``max_ticks``, default the horizon)."""
    from learch.evaluation.episodes import rollout_policy

    runs = [rollout_policy(policy, scenario, start, max_ticks=max_ticks)
            for scenario in scenarios for start in scenario.starts]
    return Validation(tuple((bool(e.success), int(e.avoidable_collisions)) for e in runs))


def retrain(model, new: Sequence, settings: CorrectionSettings = CorrectionSettings(), *,
            goal: Goal | None = None, make: Callable[[], object] | None = None,
            validate: Callable[[object], tuple] | None = None,
            callback: Callable | None = None) -> Retrained:
    """Add ``new`` to ``model`` (``None``: ``make()``) on the trainer's schedule (module
    docstring). ``validate(model)`` returns a score tuple, larger is better; with
    ``settings.rollback`` a correction whose model scores lower is rolled back."""
    began = time.perf_counter()
    fresh = model is None or not getattr(model, "is_fitted", False)
    if model is None:
        model = make()
    guard = validate is not None and settings.rollback and not fresh and goal is not None
    before = validate(model) if guard else None
    previous = model
    if guard:
        model = fork(model)
    budget = settings.initial_iter if fresh else settings.iter_per_demo * len(new)
    state = None if goal is None else GoalState(goal, 0, settings.goal_iter, settings.goal)
    iterations, first, waited, waited_iterations = 0, True, None, None
    while first or budget > 0:
        size = settings.batch if state is None else settings.goal_batch
        n_iter = min(size, budget) if budget > 0 else size
        train_batch(model, new if first else (), n_iter, settings.weight, callback)
        first, iterations, budget = False, iterations + n_iter, max(0, budget - n_iter)
        if state is not None:
            again = state.retry(n_iter)
            state = state.after(model, n_iter)
            if state is None and again is not None and guard and validate(model) < before:
                state = again  # the fix holds, the training starts got worse: train on
            if state is not None:
                budget = max(budget, settings.goal_batch)
            else:
                waited, waited_iterations = time.perf_counter() - began, iterations
    held = None if goal is None else goal_holds(model, goal, settings.goal)
    if guard and validate(model) < before:
        return Retrained(previous, iterations, time.perf_counter() - began, held, True, waited,
                         waited_iterations)
    return Retrained(model, iterations, time.perf_counter() - began, held, False, waited,
                     waited_iterations)


__all__ = ["GOALS", "CorrectionSettings", "Goal", "GoalState", "Retrained", "Validation",
           "copies", "correction_goal", "fork", "goal_holds", "retrain", "train_batch",
           "validate_on", "weighted"]
