"""What the trainer keeps per model (docs/design.md §3, §6): its settings, one :class:`Slot` per
(scenario, N), the goal of a correction, and the :class:`SlotStatus` copies the Train tab
shows. Plain data; the locking and the thread live in :mod:`learch_app.trainer`."""

from __future__ import annotations

import dataclasses
import enum
import json
import math

from learch.demos.files import Demonstration
from learch.teach.corrections import Goal, GoalState  # noqa: F401 - the trainer's names
from learch.policies import PRESETS

DEFAULT_STEPS = (1, 5)
LEARNERS: dict[str, dict] = {name: PRESETS[name].learner_params() for name in ("paper", "safe")}
"""``serve --learner``: the options of every model the app trains, from the presets of
:mod:`learch.policies`. ``paper``: the paper's method (Learch's defaults, acting by the plain
argmin); ``safe``: :data:`learch.policies.SAFE`, the configuration chosen on validation data for
collision- and freezing-free navigation (docs/results/RESULTS.md, "Beyond the paper"): the
step-shared cost, the route-aware goal sign and the turn feature, acting under the shield."""
HISTORY_FIELDS = ("classifier_error", "error_with_loss", "error_without_loss", "refined",
                  "updated", "n_instances", "seconds")


@dataclasses.dataclass(frozen=True)
class TrainSettings:
    steps: tuple[int, ...] = DEFAULT_STEPS
    """The N trained for every scenario that has demonstrations."""
    initial_iter: int = 60
    """Iterations of a new model's first training."""
    iter_per_demo: int = 10
    """Iterations added to the budget by each new demonstration (a correction, too)."""
    batch: int = 10
    """Iterations between two saves and snapshots."""
    correction_weight: int = 25
    """A ``correction`` joins as this many copies of its demonstrated stretch: the person
    pointed at one mistake, and one instance among hundreds barely moves AdaBoost's stumps."""
    correction_iter: int = 60
    """After a correction made on a model, that model trains in batches until its goal holds
    (``correction_goal``), or this many iterations have passed."""
    correction_goal: str = "fix"
    """A correction's goal (:data:`learch.teach.corrections.GOALS`): ``fix``, the model
    replayed from the start keeps clear of the trouble it was heading for at the take-over (what
    the page checks after the hand-back), or its first command where no trouble was ahead;
    ``first``, the teacher's first command at the take-over tick; ``stretch``, every teacher
    command of the stretch."""
    correction_batch: int = 2
    """While a correction's goal does not hold, batches are this short (the page waits for
    it; ``learch.teach.corrections.CorrectionSettings.goal_batch``)."""
    learner_options: dict = dataclasses.field(default_factory=dict)
    """Extra keyword arguments of :class:`learch.learn.Learch` (e.g. ``n_stumps``)."""
    correction_rollback: bool = True
    """After a correction's retrain, drive the corrected model from the scenario's training
    starts; if it does worse there than before the correction, roll the correction back
    (:class:`Guard`, :func:`learch.teach.corrections.validate_on`)."""
    validation_ticks: int | None = 100
    """Episodes of that check are cut at this many ticks (``None``: the horizon)."""


def record_dict(record) -> dict:
    """The history fields of a learner's iteration record, JSON-ready."""
    return {name: _plain(getattr(record, name, None)) for name in HISTORY_FIELDS}


MAX_BUDGET = 1_000_000
"""The largest iteration budget a state file may hold."""


def read_state(text: str) -> tuple[list[str], list[dict], int]:
    """``(seen, history, budget)`` of a model's ``.state.json``: the demonstrations it has
    trained on, its iterations, and the iterations of its budget still to run when it was
    written (``0`` in files written before it was recorded); :class:`ValueError` naming the
    field if it is not what the trainer writes."""
    try:
        doc = json.loads(text)
    except RecursionError:
        raise ValueError("nested too deeply") from None
    if not isinstance(doc, dict):
        raise ValueError("expected a JSON object with 'seen' and 'history'")
    seen, history = doc.get("seen", []), doc.get("history", [])
    if not isinstance(seen, list) or not all(isinstance(name, str) for name in seen):
        raise ValueError("seen: expected a list of demonstration file names")
    if not isinstance(history, list) or not all(isinstance(h, dict) for h in history):
        raise ValueError("history: expected a list of iteration records")
    for i, record in enumerate(history):
        for name in HISTORY_FIELDS:
            value = record.get(name)
            number = isinstance(value, (int, float)) and (
                isinstance(value, bool) or math.isfinite(value))
            if value is not None and not number:
                raise ValueError(f"history[{i}].{name}: expected a number")
    budget = doc.get("budget", 0)
    if type(budget) is not int or not 0 <= budget <= MAX_BUDGET:
        raise ValueError(f"budget: expected a whole number of iterations in 0..{MAX_BUDGET:,}")
    return (list(seen), [{name: h.get(name) for name in HISTORY_FIELDS} for h in history],
            budget)


def _plain(value):
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and value != value:  # NaN is not JSON
        return None
    return value


def read_rolled_back(text: str) -> list[str]:
    """The corrections a model's ``.state.json`` says were rolled back (``[]`` in files
    written before roll-back existed); :class:`ValueError` naming the field otherwise."""
    doc = json.loads(text)
    names = doc.get("rolled_back", []) if isinstance(doc, dict) else []
    if not isinstance(names, list) or not all(isinstance(name, str) for name in names):
        raise ValueError("rolled_back: expected a list of demonstration file names")
    return list(names)


@dataclasses.dataclass(frozen=True)
class Guard:
    """A correction under the roll-back check (``TrainSettings.correction_rollback``): the
    model before it joined (``model``, a fork) and how that model did on the training starts
    (``before``), set by the batch it joins."""

    name: str
    ticket: int
    scenario: object
    model: object | None = None
    before: object | None = None
    """:class:`learch.teach.corrections.Validation` of ``model``."""
    history_at: int = 0
    seen_at: int = 0


@dataclasses.dataclass(frozen=True)
class Verdict:
    """What the roll-back check found after a correction's retrain (the page says it)."""

    name: str
    ticket: int
    n: int
    starts: int
    """Training starts driven."""
    broken: int
    """Starts the correction broke (goal no longer reached, or more avoidable collisions)."""
    rolled_back: bool


@dataclasses.dataclass(frozen=True)
class Queued:
    """A demonstration waiting to join a model."""

    name: str
    demo: Demonstration
    ticket: int


class SlotState(enum.Enum):
    TRAINING = "training"
    QUEUED = "queued"
    IDLE = "idle"
    FAILED = "failed"


@dataclasses.dataclass
class Slot:
    """One model being trained: scenario and N."""

    scenario: str
    n: int
    model: object | None = None
    """The live model; touched only by the trainer thread once training started."""
    published: object | None = None
    """The last snapshot, handed out to replays."""
    seen: list[str] = dataclasses.field(default_factory=list)
    """Names of the demonstrations the model has been given, in order."""
    pending: list[Queued] = dataclasses.field(default_factory=list)
    """Demonstrations waiting to join."""
    budget: int = 0
    history: list[dict] = dataclasses.field(default_factory=list)
    done_ticket: int = 0
    """Every demonstration with a ticket up to this one has joined and been trained on."""
    busy: bool = False
    error: str = ""
    goal: GoalState | None = None
    retry: GoalState | None = None
    """The goal that just held, to train on with if the roll-back check finds the model worse
    (:meth:`learch.teach.corrections.GoalState.retry`)."""
    reload_instances: bool = False
    """A model loaded from disk has no training instances: the demonstrations it has seen
    are given to it again (without extra iterations) with the next batch."""
    rebase: bool = False
    """A demonstration the model has seen was deleted: the next batch goes on from the saved
    model with the instances of the demonstrations still saved (as after a restart)."""
    guard: Guard | None = None
    """A correction under the roll-back check."""
    rolled_back: list[str] = dataclasses.field(default_factory=list)
    """Corrections rolled back: they do not join this model again unless kept."""
    verdicts: dict = dataclasses.field(default_factory=dict)
    """Ticket of a checked correction -> its :class:`Verdict`."""

    @property
    def iterations(self) -> int:
        return len(self.history)

    def has_pending(self, name: str) -> bool:
        return any(q.name == name for q in self.pending)

    def status(self, saved: "set[str] | None" = None) -> "SlotStatus":
        """``saved``: the names of the scenario's saved demonstrations (what the model should
        have seen); without it, every name seen counts."""
        seen = [name for name in self.seen if saved is None or name in saved]
        recent = [h["seconds"] for h in self.history[-5:] if h.get("seconds") is not None]
        return SlotStatus(
            scenario=self.scenario,
            n=self.n,
            iterations=self.iterations,
            instances=int(self.history[-1].get("n_instances") or 0) if self.history else 0,
            seconds_per_iteration=sum(recent) / len(recent) if recent else None,
            budget=self.budget,
            busy=self.busy,
            demonstrations=len(seen),
            pending=len(self.pending),
            history=tuple(dict(h) for h in self.history),
            error=self.error,
            saved=len(saved) if saved is not None else len(seen),
            behind=len(saved - set(seen)) if saved is not None else len(self.pending),
            seen=tuple(seen),
            correction=(self.goal.trained, self.goal.limit) if self.goal is not None else None,
            goal=self.goal.mode if self.goal is not None else "",
            checking=self.guard is not None and self.goal is None,
        )


@dataclasses.dataclass(frozen=True)
class SlotStatus:
    """What the Train tab shows of one model (a copy, safe to read anywhere)."""

    scenario: str
    n: int
    iterations: int
    instances: int
    seconds_per_iteration: float | None
    budget: int
    busy: bool
    demonstrations: int
    """How many of the saved demonstrations the model has trained on."""
    pending: int
    history: tuple[dict, ...]
    error: str
    saved: int = 0
    """How many demonstrations of the scenario are saved."""
    behind: int = 0
    """Saved demonstrations the model has not trained on yet (it is catching up)."""
    seen: tuple[str, ...] = ()
    """The names of the saved demonstrations the model has trained on, in order."""
    correction: tuple[int, int] | None = None
    """A correction's retrain under way: ``(iterations trained, at most)`` (it stops earlier
    once its goal holds)."""
    goal: str = ""
    """That correction's goal (:data:`learch.teach.corrections.GOALS`)."""
    checking: bool = False
    """A correction has trained and waits for the roll-back check (docs/design.md §8)."""

    @property
    def state(self) -> SlotState:
        if self.error:
            return SlotState.FAILED
        if self.busy:
            return SlotState.TRAINING
        return SlotState.QUEUED if self.budget or self.pending else SlotState.IDLE


def default_make_learner(n: int, settings: TrainSettings):
    """The trainer's model for N=``n`` (``serve --learner`` sets ``settings.learner_options``)."""
    from learch.learn import Learch

    return Learch(n_steps=n, n_iter=settings.batch, **dict(settings.learner_options))


def default_load_learner(path):
    from learch.learn import Learch

    return Learch.load(path)


def default_make_baseline():
    from learch.learn import BehaviourCloning

    return BehaviourCloning()
