"""The background trainer: LEARCH models for several N, trained incrementally (docs/design.md §3, §6).

One daemon thread owns every model while it trains; callers never wait on it. They enqueue
work (:meth:`Trainer.add`: new demonstrations; :meth:`Trainer.train_more`) and read
*snapshots* (:meth:`Trainer.snapshot`): a copy of a model published after each batch of
iterations, so that a replay acts on a consistent model while the live one keeps learning.

Per scenario and N there is one :class:`~learch_app.slots.Slot`: its model, the names of the
demonstrations it has seen, an iteration budget, its history of the paper's three error
curves. A new demonstration joins through ``partial_fit`` (training continues from the current
log-costmap) and adds ``settings.iter_per_demo`` iterations to the budget. Work runs in
batches of ``settings.batch`` iterations, slots with new demonstrations first (oldest ticket
first), then round robin; after each batch the model is saved (``Learch.save`` writes
atomically) with a ``.state.json`` beside it (demonstrations seen, history, budget left), and
loaded again at the next start: a model whose process was killed mid-budget (its first 60
iterations, say) resumes from its last batch and finishes the budget.

The behaviour-cloning baseline of a scenario is refitted on all its demonstrations after every
batch that brought new ones.

**Roll-back** of a correction that breaks the training starts: :mod:`learch_app.rollback`.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import logging
import threading
from pathlib import Path
from typing import Callable, Iterable, Sequence

from learch_app import datadir
from learch_app.rollback import Rollback
from learch_app.sharing import shared
from learch_app.slots import (Goal, GoalState, Queued, Slot, SlotStatus, TrainSettings,
                              default_load_learner, default_make_baseline, default_make_learner,
                              read_rolled_back, read_state, record_dict)
from learch.core.fileio import write_atomic
from learch.demos.files import Demonstration
from learch.teach import corrections

logger = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class Batch:
    """One batch the trainer thread runs without the lock: the slot, the live model, the
    demonstrations joining, the iterations."""

    slot: Slot
    model: object | None
    new: tuple[Queued, ...]
    iterations: int
    rebase: bool = False
    """Go on from the saved model, with the instances of the demonstrations still saved."""


class Trainer(Rollback):
    """Trains one model per (scenario, N) in a daemon thread; see the module docstring."""

    def __init__(self, models_dir: Path | str, settings: TrainSettings = TrainSettings(), *,
                 make_learner: Callable | None = None, load_learner: Callable | None = None,
                 make_baseline: Callable | None = None):
        self.models_dir = Path(models_dir)
        self.settings = settings
        self._make_learner = make_learner or default_make_learner
        self._load_learner = load_learner or default_load_learner
        self._make_baseline = make_baseline or default_make_baseline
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
                    self._catch_up(self._slot(scenario, n))
            self._changed()

    def paused(self) -> bool:
        return self._paused

    def set_paused(self, paused: bool) -> None:
        with self._wake:
            self._paused = bool(paused)
            self._changed()

    def weight(self, demo: Demonstration) -> int:
        """How many copies of ``demo`` join training (see ``TrainSettings.correction_weight``)."""
        return corrections.copies(demo, self.settings.correction_weight)

    def add(self, scenario: str, demos: Sequence[tuple[str, Demonstration]],
            goal: Goal | None = None) -> int:
        """Enqueue new demonstrations of ``scenario``; returns the ticket of the last one.

        With a ``goal`` (a correction), model ``goal.n`` is reported done with that ticket only
        once the goal holds (``TrainSettings.correction_goal``) and the roll-back check has
        run, or after ``correction_iter`` iterations.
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
                    if name not in slot.seen and not slot.has_pending(name):
                        slot.pending.append(Queued(name, demo, ticket))
                        if slot.seen or slot.iterations:
                            slot.budget += self.settings.iter_per_demo
            self._tickets[scenario] = ticket
            if goal is not None:
                slot = self._slot(scenario, goal.n)
                slot.goal = GoalState(goal, ticket, self.settings.correction_iter,
                                      self.settings.correction_goal)
                self._guard(slot, *demos[-1], ticket)
            self._baseline_stale.add(scenario)
            self._changed()
            return ticket

    def forget(self, scenario: str, name: str) -> None:
        """A deleted demonstration: it will not join models that have not seen it yet, and
        models that have go on without its instances (their next batch starts from the saved
        model, as after a restart: what it taught the costmap so far stays). A file saved
        again under that name later joins every model."""
        with self._wake:
            self._demos.get(scenario, {}).pop(name, None)
            for slot in self._slots.values():
                if slot.scenario == scenario:
                    slot.pending = [q for q in slot.pending if q.name != name]
                    if name in slot.rolled_back:
                        slot.rolled_back.remove(name)
                    if name in slot.seen:
                        slot.seen.remove(name)
                        slot.rebase = True
                        slot.budget += self.settings.iter_per_demo
            self._baseline_stale.add(scenario)
            self._changed()

    def done(self, scenario: str, n: int, ticket: int | None) -> bool:
        """Whether the model (scenario, n) has trained on every demonstration up to ``ticket``."""
        with self._lock:
            slot = self._slots.get((scenario, n))
            if slot is None:
                return False
            if ticket is not None and slot.guard is not None and ticket >= slot.guard.ticket:
                return False  # the roll-back check has not run yet
            return ticket is None or slot.done_ticket >= ticket

    def train_more(self, scenario: str, iterations: int | None = None) -> None:
        with self._wake:
            for n in self._steps:
                self._slot(scenario, n).budget += iterations or self.settings.batch * 2
            self._changed()

    def snapshot(self, scenario: str, n: int):
        """The last published copy of model (scenario, n), or ``None`` before its first batch."""
        with self._lock:
            slot = self._slots.get((scenario, n))
            return None if slot is None else slot.published

    def baseline(self, scenario: str):
        with self._lock:
            return self._baselines.get(scenario)

    def status(self, scenario: str) -> list[SlotStatus]:
        """Per N ticked: what it has trained on, against the saved demonstrations."""
        with self._lock:
            saved = set(self._demos.get(scenario, {}))
            return [self._slots.get((scenario, n), Slot(scenario, n)).status(saved)
                    for n in self._steps]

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
            baseline_path = self.models_dir / scenario / "baseline.json"
            if baseline_path.is_file():
                try:
                    self._baselines[scenario] = shared(
                        type(self._make_baseline()).load(baseline_path))
                except Exception as error:
                    logger.warning("%s: not loaded (%s)", baseline_path, error)
            for n in self._steps:
                slot = self._slot(scenario, n, fresh_budget=False)
                loaded = self._load_slot(slot)
                # deleted while no server ran: their instances are not reloaded either
                slot.seen = [name for name in slot.seen if name in demos]
                slot.rolled_back = [name for name in slot.rolled_back if name in demos]
                for ticket, (name, demo) in enumerate(demos.items(), start=1):
                    if name not in slot.seen and name not in slot.rolled_back:
                        slot.pending.append(Queued(name, demo, ticket))
                if not loaded:
                    slot.budget = self.settings.initial_iter if slot.pending else 0
                else:
                    slot.done_ticket = 0 if slot.pending else len(demos)
                    slot.budget += self.settings.iter_per_demo * len(slot.pending)
            self._changed()

    # ---------------------------------------------------------------- internals

    def _changed(self) -> None:
        """Under the lock: something shown changed; wake the trainer thread."""
        self.version += 1
        self._wake.notify_all()

    def _path(self, scenario: str, n: int) -> Path:
        return self.models_dir / scenario / f"learch-n{n}.json"

    def _catch_up(self, slot: Slot) -> None:
        """Under the lock: every saved demonstration the slot has not seen nor queued joins
        it (a model ticked again after demonstrations came while it was not)."""
        ticket = self._tickets.get(slot.scenario, 0)
        for name, demo in self._demos.get(slot.scenario, {}).items():
            if name not in slot.seen and not slot.has_pending(name) \
                    and name not in slot.rolled_back:
                slot.pending.append(Queued(name, demo, ticket))
                if slot.seen or slot.iterations:
                    slot.budget += self.settings.iter_per_demo

    def _slot(self, scenario: str, n: int, fresh_budget: bool = True) -> Slot:
        key = (scenario, n)
        if key not in self._slots:
            slot = Slot(scenario, n)
            if fresh_budget:
                slot.budget = self.settings.initial_iter
                for ticket, (name, demo) in enumerate(self._demos.get(scenario, {}).items(), 1):
                    slot.pending.append(Queued(name, demo, ticket))
            self._slots[key] = slot
        return self._slots[key]

    def _load_slot(self, slot: Slot) -> bool:
        """A saved model and its state file; ``False`` (the model trains afresh) if either
        does not load. A state file that is not what the trainer writes is set aside."""
        path = self._path(slot.scenario, slot.n)
        state_path = path.with_suffix(".state.json")
        if not path.is_file():
            return False
        try:
            model = self._load_learner(path)
        except Exception as error:
            logger.warning("%s: not loaded, training afresh (%s)", path, error)
            return False
        try:
            text = state_path.read_text(encoding="utf-8") if state_path.is_file() else "{}"
            seen, history, budget = read_state(text)
            rolled_back = read_rolled_back(text)
        except (OSError, ValueError) as error:
            aside = datadir.set_aside(state_path)
            logger.warning("%s: not loaded, N=%d of %r trains afresh (%s)%s", state_path,
                           slot.n, slot.scenario, error,
                           f"; set aside as {aside.name}" if aside is not None else "")
            return False
        slot.model = model
        slot.published = shared(copy.deepcopy(model))  # the live model trains on apart
        slot.reload_instances = True
        slot.seen = seen
        slot.history = history
        slot.budget = budget  # a training cut short (a kill -9, a crash) finishes its budget
        slot.rolled_back = rolled_back
        return True

    def _pick(self) -> Slot | None:
        """The next slot to train: pending demonstrations first (oldest ticket), then budget."""
        slots = [s for s in self._slots.values() if s.n in self._steps]
        waiting = [s for s in slots if s.pending]
        if waiting:
            return min(waiting, key=lambda s: (s.pending[0].ticket, s.n))
        ready = [s for s in slots if s.budget > 0 and (s.seen or s.pending)]
        if not ready:
            return None
        self._turn += 1
        return ready[self._turn % len(ready)]

    def _run(self) -> None:
        while True:
            with self._wake:
                work = self._next_work()
                if work is None:
                    return
                stale, batch = work
            for scenario in stale:
                self._fit_baseline(scenario)
            if batch is None:
                continue
            slot = batch.slot
            try:
                model, error = self._train(batch), ""
            except Exception as exc:  # e.g. no instance yet (demonstrations shorter than N)
                logger.warning("training N=%d on %r failed: %s: %s", slot.n, slot.scenario,
                               type(exc).__name__, exc,
                               exc_info=logger.isEnabledFor(logging.DEBUG))
                model, error = None, f"training failed: {type(exc).__name__}: {exc}"
            published = None if model is None else self._publish(slot, model)
            goal, after = self._check_goal(slot, published, batch)  # a search: no lock held
            with self._lock:
                self._finish(batch, model, published, error, goal, after)
            self._check_guard(slot, published is not None)
            if published is not None:
                self._save_state(slot)
            with self._lock:
                slot.busy = False  # only now: idle() means every file is written
                self._changed()

    def _next_work(self) -> tuple[list[str], Batch | None] | None:
        """Under the lock: wait for work; the stale baselines and the next batch (``None``
        once stopped)."""
        while not self._stop:
            slot = None if self._paused else self._pick()
            if slot is not None or (self._baseline_stale and not self._paused):
                break
            self._wake.wait(0.5)
        if self._stop:
            return None
        stale = sorted(self._baseline_stale)
        self._baseline_stale.clear()
        batch = None
        if slot is not None:
            slot.busy = True
            new = tuple(slot.pending)
            slot.pending.clear()
            # a batch with new demonstrations always runs, even on an empty budget
            iterations = min(self.settings.batch, slot.budget) if slot.budget > 0 \
                else self.settings.batch
            if slot.goal is not None:  # the page waits for the goal: check it often
                iterations = min(iterations, self.settings.correction_batch)
            batch = Batch(slot, slot.model, new, iterations, rebase=slot.rebase)
            slot.rebase = False
        self._changed()
        return stale, batch

    def _check_goal(self, slot: Slot, published, batch: Batch):
        """``(goal, goal after the batch)`` of a correction waiting on the slot (else ``None``s),
        checked without the lock every tick needs: the check acts with the model."""
        with self._lock:
            goal = slot.goal
        if goal is None or published is None:
            return None, None
        return goal, goal.after(published, batch.iterations)

    def _finish(self, batch: Batch, model, published, error: str, goal=None,
                after=None) -> None:
        """Under the lock: record a batch's outcome (and the progress of the correction goal
        ``goal``, ``after`` the batch: :meth:`_check_goal`); the slot stays busy until its
        state file is written."""
        slot = batch.slot
        slot.error = error
        if published is None:
            slot.budget = 0  # the demonstrations that failed are dropped, not retried
            self._changed()
            return
        slot.model = model
        slot.published = published
        known = self._demos.get(slot.scenario, {})
        slot.seen.extend(q.name for q in batch.new if q.name in known)
        if any(q.name not in known for q in batch.new):  # deleted during the batch
            slot.rebase = True
        slot.budget = max(0, slot.budget - batch.iterations)
        done = max((q.ticket for q in batch.new), default=slot.done_ticket)
        if goal is not None and slot.goal is goal:  # (a newer goal waits for its own batch)
            slot.goal = after
            if slot.goal is None:
                slot.retry = goal.retry(batch.iterations)
                done = max(done, goal.ticket)
            else:
                slot.budget = max(slot.budget, self.settings.batch)
                done = min(done, goal.ticket - 1)
        slot.done_ticket = max(slot.done_ticket, done)
        self._changed()

    def _train(self, batch: Batch):
        """One batch of iterations; runs on the trainer thread only, no lock held."""
        slot, model = batch.slot, batch.model
        if batch.rebase and model is not None:
            model = self._rebased(slot)
        if (slot.reload_instances or batch.rebase) and model is not None:
            with self._lock:
                known = self._demos.get(slot.scenario, {})
                seen = [known[name] for name in slot.seen if name in known]
            corrections.train_batch(model, seen, 0, self.settings.correction_weight)
            slot.reload_instances = False

        def callback(record) -> None:
            with self._lock:
                slot.history.append(record_dict(record))
                self._changed()

        if model is None:
            model = self._make_learner(slot.n, self.settings)
        else:
            self._guard_before(batch, model)
        return corrections.train_batch(model, [q.demo for q in batch.new], batch.iterations,
                                       self.settings.correction_weight, callback)

    def _rebased(self, slot: Slot):
        """The model as last saved (no instances), to go on without a deleted
        demonstration's; the published snapshot's copy if the file does not load."""
        path = self._path(slot.scenario, slot.n)
        try:
            return self._load_learner(path)
        except Exception as error:
            logger.warning("%s: not reloaded (%s); going on from the last snapshot", path,
                           error)
            with self._lock:
                return copy.deepcopy(slot.published)

    def _publish(self, slot: Slot, model):
        """Save the model (atomically) and return a snapshot to act with: the saved file loaded
        back, which acts exactly as the model and shares nothing with it, safe to act with
        from every tab's thread at once (:func:`learch_app.sharing.shared`)."""
        path = self._path(slot.scenario, slot.n)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            model.save(path)
            return shared(self._load_learner(path))
        except Exception as error:
            logger.warning("could not save %s: %s", path, error)
            return shared(copy.deepcopy(model))

    def _save_state(self, slot: Slot) -> None:
        """The ``.state.json`` beside a model: the demonstrations it has seen, its history, the
        iterations of its budget still to run (so that a restart after a kill finishes it)."""
        path = self._path(slot.scenario, slot.n).with_suffix(".state.json")
        with self._lock:
            state = {"seen": list(slot.seen), "history": list(slot.history),
                     "budget": slot.budget, "rolled_back": list(slot.rolled_back)}
        try:
            write_atomic(path, json.dumps(state))
        except OSError as error:
            logger.warning("could not save %s: %s", path, error)

    def _fit_baseline(self, scenario: str) -> None:
        with self._lock:
            demos = list(self._demos.get(scenario, {}).values())
        if not demos:
            return
        try:
            baseline = self._make_baseline().fit(demos)
        except Exception as error:
            logger.warning("baseline on %r not trained (%s)", scenario, error)
            return
        with self._lock:
            self._baselines[scenario] = shared(baseline)
            self._changed()
        try:
            path = self.models_dir / scenario / "baseline.json"
            path.parent.mkdir(parents=True, exist_ok=True)
            baseline.save(path)
        except Exception as error:
            logger.warning("could not save the baseline of %r: %s", scenario, error)
