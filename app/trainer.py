"""The background trainer: LEARCH models for several N, trained incrementally (DESIGN §3, §6).

One daemon thread owns every model while it trains; callers never wait on it. They enqueue
work (:meth:`Trainer.add`: new demonstrations; :meth:`Trainer.train_more`) and read
*snapshots* (:meth:`Trainer.snapshot`): a copy of a model published after each batch of
iterations, so that a replay acts on a consistent model while the live one keeps learning.

Per scenario and N there is one :class:`Slot`: its model, the names of the demonstrations it
has seen, an iteration budget, its history of the paper's three error curves. A new
demonstration joins through ``partial_fit`` (training continues from the current log-costmap)
and adds ``settings.iter_per_demo`` iterations to the budget. Work runs in batches of
``settings.batch`` iterations, slots with new demonstrations first (oldest ticket first), then
round robin; after each batch the model is saved (``Learch.save`` writes atomically) with a
``.state.json`` beside it (demonstrations seen, history), and loaded again at the next start.

The behaviour-cloning baseline of a scenario is refitted on all its demonstrations after every
batch that brought new ones.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import threading
from pathlib import Path
from typing import Callable, Iterable, Sequence

from learch.core.fileio import write_atomic
from learch.demos.files import Demonstration

DEFAULT_STEPS = (1, 5)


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
    """After a correction made on a model, that model trains in batches until it takes the
    corrected command at the take-over tick, or this many iterations have passed."""
    learner_options: dict = dataclasses.field(default_factory=dict)
    """Extra keyword arguments of :class:`learch.learn.learner.Learch` (e.g. ``n_stumps``)."""


HISTORY_FIELDS = ("classifier_error", "error_with_loss", "error_without_loss", "refined",
                  "updated", "n_instances", "seconds")


def record_dict(record) -> dict:
    """The history fields of a learner's iteration record, JSON-ready."""
    return {name: _plain(getattr(record, name, None)) for name in HISTORY_FIELDS}


def _plain(value):
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and value != value:  # NaN is not JSON
        return None
    return value


def _write_json(path: Path, data) -> None:
    write_atomic(path, json.dumps(data))


@dataclasses.dataclass(frozen=True)
class Goal:
    """What a correction asks of model ``n``: ``command`` in ``world`` (the take-over tick)."""

    n: int
    world: object
    command: str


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
    pending: list[tuple[str, Demonstration, int]] = dataclasses.field(default_factory=list)
    """Demonstrations waiting to join: (name, demonstration, ticket)."""
    budget: int = 0
    history: list[dict] = dataclasses.field(default_factory=list)
    done_ticket: int = 0
    """Every demonstration with a ticket up to this one has joined and been trained on."""
    busy: bool = False
    error: str = ""
    goal: tuple[Goal, int, int] | None = None
    """A correction's goal, its ticket and the iterations it may still take."""
    reload_instances: bool = False
    """A model loaded from disk has no training instances: the demonstrations it has seen
    are given to it again (without extra iterations) with the next batch."""

    @property
    def iterations(self) -> int:
        return len(self.history)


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
    pending: int
    history: tuple[dict, ...]
    error: str


def _acts(model, world) -> str | None:
    try:
        return model.act(world)
    except Exception:  # a model that cannot act there cannot meet the goal
        return None


def _default_make_learner(n: int, settings: TrainSettings):
    from learch.learn.learner import Learch

    options = dict(settings.learner_options)
    return Learch(n_steps=n, n_iter=settings.batch, **options)


def _default_load_learner(path: Path):
    from learch.learn.learner import Learch

    return Learch.load(path)


def _default_make_baseline():
    from learch.learn.baseline import BehaviourCloning

    return BehaviourCloning()


class Trainer:
    """Trains one model per (scenario, N) in a daemon thread; see the module docstring."""

    def __init__(self, models_dir: Path | str, settings: TrainSettings = TrainSettings(), *,
                 make_learner: Callable | None = None, load_learner: Callable | None = None,
                 make_baseline: Callable | None = None, log: Callable[[str], None] = print):
        self.models_dir = Path(models_dir)
        self.settings = settings
        self._make_learner = make_learner or _default_make_learner
        self._load_learner = load_learner or _default_load_learner
        self._make_baseline = make_baseline or _default_make_baseline
        self._log = log
        self._lock = threading.RLock()
        self._wake = threading.Condition(self._lock)
        self._steps = tuple(sorted(set(settings.steps)))
        self._slots: dict[tuple[str, int], Slot] = {}
        self._demos: dict[str, dict[str, Demonstration]] = {}
        self._tickets: dict[str, int] = {}
        self._baselines: dict[str, object] = {}
        self._baseline_stale: set[str] = set()
        self._paused = False
        self._stop = False
        self._thread: threading.Thread | None = None
        self._turn = 0
        self.version = 0
        """Grows whenever something shown on the page changed (history, snapshot, status)."""

    # ---------------------------------------------------------------- public, any thread

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="learch-trainer", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 10.0) -> None:
        with self._wake:
            self._stop = True
            self._wake.notify_all()
        if self._thread is not None:
            self._thread.join(timeout)

    def steps(self) -> tuple[int, ...]:
        with self._lock:
            return self._steps

    def set_steps(self, steps: Iterable[int]) -> None:
        """Train these N (each in 1..5) for every scenario from now on."""
        chosen = tuple(sorted({int(n) for n in steps}))
        if not chosen or any(not 1 <= n <= 5 for n in chosen):
            raise ValueError(f"steps must be a non-empty set of N in 1..5, got {steps!r}")
        with self._wake:
            self._steps = chosen
            for scenario in list(self._demos):
                for n in chosen:
                    self._slot(scenario, n)
            self._bump()
            self._wake.notify_all()

    def paused(self) -> bool:
        return self._paused

    def set_paused(self, paused: bool) -> None:
        with self._wake:
            self._paused = bool(paused)
            self._bump()
            self._wake.notify_all()

    def weight(self, demo: Demonstration) -> int:
        """How many copies of ``demo`` join training (see ``TrainSettings.correction_weight``)."""
        return max(1, self.settings.correction_weight) if demo.source == "correction" else 1

    def add(self, scenario: str, demos: Sequence[tuple[str, Demonstration]],
            goal: Goal | None = None) -> int:
        """Enqueue new demonstrations of ``scenario``; returns the ticket of the last one.

        With a ``goal`` (a correction), model ``goal.n`` is reported done with that ticket only
        once it takes ``goal.command`` in ``goal.world``, or after ``correction_iter``
        iterations.
        """
        with self._wake:
            known = self._demos.setdefault(scenario, {})
            ticket = self._tickets.get(scenario, 0)
            for name, demo in demos:
                if name in known:
                    continue
                known[name] = demo
                ticket += 1
                for n in self._steps:
                    slot = self._slot(scenario, n)
                    if name not in slot.seen and all(p[0] != name for p in slot.pending):
                        slot.pending.append((name, demo, ticket))
                        if slot.seen or slot.iterations:
                            slot.budget += self.settings.iter_per_demo
            self._tickets[scenario] = ticket
            if goal is not None:
                self._slot(scenario, goal.n).goal = (goal, ticket, self.settings.correction_iter)
            self._baseline_stale.add(scenario)
            self._bump()
            self._wake.notify_all()
            return ticket

    def forget(self, scenario: str, name: str) -> None:
        """A deleted demonstration: it will not join models that have not seen it yet."""
        with self._lock:
            self._demos.get(scenario, {}).pop(name, None)
            for slot in self._slots.values():
                if slot.scenario == scenario:
                    slot.pending = [p for p in slot.pending if p[0] != name]
            self._baseline_stale.add(scenario)
            self._wake.notify_all()

    def ticket(self, scenario: str) -> int:
        """The ticket of the latest demonstration of ``scenario`` (0 if none)."""
        with self._lock:
            return self._tickets.get(scenario, 0)

    def done(self, scenario: str, n: int, ticket: int | None) -> bool:
        """Whether the model (scenario, n) has trained on every demonstration up to ``ticket``."""
        with self._lock:
            slot = self._slots.get((scenario, n))
            if slot is None:
                return False
            return ticket is None or slot.done_ticket >= ticket

    def train_more(self, scenario: str, iterations: int | None = None) -> None:
        with self._wake:
            for n in self._steps:
                self._slot(scenario, n).budget += iterations or self.settings.batch * 2
            self._bump()
            self._wake.notify_all()

    def snapshot(self, scenario: str, n: int):
        """The last published copy of model (scenario, n), or ``None`` before its first batch."""
        with self._lock:
            slot = self._slots.get((scenario, n))
            return None if slot is None else slot.published

    def baseline(self, scenario: str):
        with self._lock:
            return self._baselines.get(scenario)

    def status(self, scenario: str) -> list[SlotStatus]:
        with self._lock:
            out = []
            for n in self._steps:
                slot = self._slots.get((scenario, n))
                if slot is None:
                    slot = Slot(scenario, n)
                recent = [h["seconds"] for h in slot.history[-5:] if h.get("seconds") is not None]
                out.append(SlotStatus(
                    scenario=scenario,
                    n=n,
                    iterations=slot.iterations,
                    instances=int(slot.history[-1].get("n_instances") or 0) if slot.history else 0,
                    seconds_per_iteration=sum(recent) / len(recent) if recent else None,
                    budget=slot.budget,
                    busy=slot.busy,
                    demonstrations=len(slot.seen),
                    pending=len(slot.pending),
                    history=tuple(dict(h) for h in slot.history),
                    error=slot.error,
                ))
            return out

    def idle(self) -> bool:
        """Nothing left to do (no pending demonstration, no budget, no batch running)."""
        with self._lock:
            return not any(s.busy or s.pending or s.budget > 0 for s in self._slots.values()) \
                and not self._baseline_stale

    def load_saved(self, scenario: str, demos: dict[str, Demonstration]) -> None:
        """At start: the demonstrations of ``scenario`` on disk, and its saved models.

        A saved model resumes with the demonstrations it has seen; the others join it. A
        model file that does not load is reported and that model starts afresh.
        """
        with self._wake:
            self._demos[scenario] = dict(demos)
            self._tickets[scenario] = len(demos)
            self._baseline_stale.add(scenario)
            folder = self.models_dir / scenario
            baseline_path = folder / "baseline.json"
            if baseline_path.is_file():
                try:
                    self._baselines[scenario] = type(self._make_baseline()).load(baseline_path)
                except Exception as error:
                    self._log(f"learch-nav: {baseline_path}: not loaded ({error})")
            for n in self._steps:
                slot = self._slot(scenario, n, fresh_budget=False)
                loaded = self._load_slot(slot)
                for ticket, (name, demo) in enumerate(demos.items(), start=1):
                    if name not in slot.seen:
                        slot.pending.append((name, demo, ticket))
                if not loaded:
                    slot.budget = self.settings.initial_iter if slot.pending else 0
                else:
                    slot.done_ticket = 0 if slot.pending else len(demos)
                    slot.budget = self.settings.iter_per_demo * len(slot.pending)
            self._bump()
            self._wake.notify_all()

    # ---------------------------------------------------------------- internals

    def _bump(self) -> None:
        self.version += 1

    def _path(self, scenario: str, n: int) -> Path:
        return self.models_dir / scenario / f"learch-n{n}.json"

    def _slot(self, scenario: str, n: int, fresh_budget: bool = True) -> Slot:
        key = (scenario, n)
        if key not in self._slots:
            slot = Slot(scenario, n)
            if fresh_budget:
                slot.budget = self.settings.initial_iter
                for ticket, (name, demo) in enumerate(self._demos.get(scenario, {}).items(), 1):
                    slot.pending.append((name, demo, ticket))
            self._slots[key] = slot
        return self._slots[key]

    def _load_slot(self, slot: Slot) -> bool:
        path = self._path(slot.scenario, slot.n)
        state_path = path.with_suffix(".state.json")
        if not path.is_file():
            return False
        try:
            model = self._load_learner(path)
            state = json.loads(state_path.read_text(encoding="utf-8")) if state_path.is_file() \
                else {}
        except Exception as error:
            self._log(f"learch-nav: {path}: not loaded, training afresh ({error})")
            return False
        slot.model = model
        slot.published = model
        slot.reload_instances = True
        slot.seen = [str(name) for name in state.get("seen", [])]
        slot.history = [dict(h) for h in state.get("history", [])]
        return True

    def _pick(self) -> Slot | None:
        """The next slot to train: pending demonstrations first (oldest ticket), then budget."""
        slots = [s for s in self._slots.values() if s.n in self._steps]
        waiting = [s for s in slots if s.pending]
        if waiting:
            return min(waiting, key=lambda s: (s.pending[0][2], s.n))
        ready = [s for s in slots if s.budget > 0 and (s.seen or s.pending)]
        if not ready:
            return None
        self._turn += 1
        return ready[self._turn % len(ready)]

    def _run(self) -> None:
        while True:
            with self._wake:
                while not self._stop:
                    slot = None if self._paused else self._pick()
                    if slot is not None or (self._baseline_stale and not self._paused):
                        break
                    self._wake.wait(0.5)
                if self._stop:
                    return
                stale = sorted(self._baseline_stale)
                self._baseline_stale.clear()
                if slot is not None:
                    slot.busy = True
                    new = list(slot.pending)
                    slot.pending.clear()
                    # a batch with new demonstrations always runs, even on an empty budget
                    iterations = min(self.settings.batch, slot.budget) if slot.budget > 0 \
                        else self.settings.batch
                    model = slot.model
                self._bump()
            for scenario in stale:
                self._fit_baseline(scenario)
            if slot is None:
                continue
            try:
                model = self._train(slot, model, new, iterations)
                error = ""
            except Exception as exc:  # e.g. no instance yet (demonstrations shorter than N)
                self._log(f"learch-nav: training N={slot.n} on {slot.scenario!r} failed: "
                          f"{type(exc).__name__}: {exc}")
                model, error = None, f"training failed: {type(exc).__name__}: {exc}"
            published = None if model is None else self._publish(slot, model)
            with self._lock:
                slot.busy = False
                slot.error = error
                if published is not None:
                    slot.model = model
                    slot.published = published
                    slot.seen.extend(name for name, _, _ in new)
                    slot.budget = max(0, slot.budget - iterations)
                    done = max((t for _, _, t in new), default=slot.done_ticket)
                    if slot.goal is not None:
                        goal, ticket, left = slot.goal
                        left -= iterations
                        if left <= 0 or _acts(published, goal.world) == goal.command:
                            slot.goal = None
                            done = max(done, ticket)
                        else:
                            slot.goal = (goal, ticket, left)
                            slot.budget = max(slot.budget, self.settings.batch)
                            done = min(done, ticket - 1)
                    slot.done_ticket = max(slot.done_ticket, done)
                else:
                    slot.budget = 0  # the demonstrations that failed are dropped, not retried
                self._bump()
            if published is not None:
                self._save_state(slot)

    def _train(self, slot: Slot, model, new: list, iterations: int):
        """One batch of iterations; runs on the trainer thread only, no lock held."""
        demos = [demo for _, demo, _ in new for _ in range(self.weight(demo))]
        if slot.reload_instances and model is not None:
            with self._lock:
                known = self._demos.get(slot.scenario, {})
                seen = [known[name] for name in slot.seen if name in known]
            model.partial_fit([d for d in seen for _ in range(self.weight(d))], n_iter=0)
            slot.reload_instances = False

        def callback(record) -> None:
            with self._lock:
                slot.history.append(record_dict(record))
                self._bump()

        if model is None:
            model = self._make_learner(slot.n, self.settings)
            model.partial_fit(demos, n_iter=iterations, callback=callback)
        else:
            model.partial_fit(demos, n_iter=iterations, callback=callback)
        return model

    def _publish(self, slot: Slot, model):
        """Save the model (atomically) and return a snapshot to act with: the saved file loaded
        back, which acts exactly as the model and shares nothing with it."""
        path = self._path(slot.scenario, slot.n)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            model.save(path)
            return self._load_learner(path)
        except Exception as error:
            self._log(f"learch-nav: could not save {path}: {error}")
            return copy.deepcopy(model)

    def _save_state(self, slot: Slot) -> None:
        """The ``.state.json`` beside a model: the demonstrations it has seen, its history."""
        path = self._path(slot.scenario, slot.n).with_suffix(".state.json")
        with self._lock:
            state = {"seen": list(slot.seen), "history": list(slot.history)}
        try:
            _write_json(path, state)
        except OSError as error:
            self._log(f"learch-nav: could not save {path}: {error}")

    def _fit_baseline(self, scenario: str) -> None:
        with self._lock:
            demos = list(self._demos.get(scenario, {}).values())
        if not demos:
            return
        try:
            baseline = self._make_baseline().fit(demos)
        except Exception as error:
            self._log(f"learch-nav: baseline on {scenario!r} not trained ({error})")
            return
        with self._lock:
            self._baselines[scenario] = baseline
            self._bump()
        try:
            path = self.models_dir / scenario / "baseline.json"
            path.parent.mkdir(parents=True, exist_ok=True)
            baseline.save(path)
        except Exception as error:
            self._log(f"learch-nav: could not save the baseline of {scenario!r}: {error}")
