"""Rolling back a correction that breaks the training starts (docs/design.md §8; issue 16, item 2):
the part of :class:`learch_app.trainer.Trainer` that guards corrections.

With ``settings.correction_rollback`` (on by default), a correction made on a model is *guarded* (:class:`~learch_app.slots.Guard`). The batch it joins first forks the model
and drives it from the scenario's training starts
(:func:`learch.teach.corrections.validate_on`); once the correction's goal is done, the
retrained model drives from them too. If it does worse (fewer starts reach the goal, or more
avoidable collisions) while a ``fix`` goal still has iterations left, the model trains on
towards the goal and is checked again the next time the fix holds
(:meth:`learch.teach.corrections.GoalState.retry`); otherwise the correction is rolled back:
the model is the fork again (saved, and published), the correction leaves its ``seen`` for ``rolled_back`` (kept in the state file,
so a restart does not bring it back), and :meth:`Trainer.verdict` tells the page how many
starts it broke. :meth:`Trainer.keep` trains on it anyway. The correction's ticket is not
:meth:`Trainer.done` until the check has run.
"""

from __future__ import annotations

import dataclasses
import logging

from learch_app.slots import Goal, GoalState, Guard, Queued, Slot, Verdict
from learch.teach import corrections

logger = logging.getLogger(__name__)


class Rollback:
    """The roll-back check of :class:`learch_app.trainer.Trainer` (its lock, slots, demonstrations
    and settings; see the module docstring)."""

    def _guard(self, slot: Slot, name: str, demo, ticket: int) -> None:
        """Under the lock: a correction made on a model (one that has trained) is guarded."""
        if self.settings.correction_rollback and (slot.seen or slot.iterations) \
                and slot.has_pending(name):
            slot.guard = Guard(name, ticket, demo.scenario)

    def verdict(self, scenario: str, n: int, ticket: int | None) -> Verdict | None:
        """What the roll-back check found for the correction of ``ticket`` on model
        (scenario, n), ``None`` if it was not checked."""
        with self._lock:
            slot = self._slots.get((scenario, n))
            return None if slot is None or ticket is None else slot.verdicts.get(ticket)

    def keep(self, scenario: str, name: str, goal: Goal | None = None) -> int:
        """A rolled-back correction joins again, unguarded (the person chose to keep it);
        returns its new ticket. With a ``goal``, as in :meth:`add`."""
        with self._wake:
            demo = self._demos.get(scenario, {}).get(name)
            slots = [s for s in self._slots.values()
                     if s.scenario == scenario and name in s.rolled_back]
            if demo is None or not slots:
                raise KeyError(f"{name}: no rolled-back correction of that name in {scenario!r}")
            ticket = self._tickets[scenario] = self._tickets.get(scenario, 0) + 1
            for slot in slots:
                slot.rolled_back.remove(name)
                slot.pending.append(Queued(name, demo, ticket))
                slot.budget += self.settings.iter_per_demo
                if goal is not None and goal.n == slot.n:
                    slot.goal = GoalState(goal, ticket, self.settings.correction_iter,
                                          self.settings.correction_goal)
            self._changed()
            return ticket

    def _validate(self, model, scenario):
        """The roll-back check's drive from the training starts (trainer thread, no lock)."""
        return corrections.validate_on(model, [scenario], self.settings.validation_ticks)

    def _guard_before(self, batch: Batch, model) -> None:
        """The batch a guarded correction joins: fork the model and drive it from the training
        starts before it trains (trainer thread, no lock)."""
        slot = batch.slot
        with self._lock:
            guard = slot.guard
            history_at, seen_at = len(slot.history), len(slot.seen)
        if guard is None or guard.before is not None \
                or not any(q.name == guard.name for q in batch.new):
            return
        try:
            before = self._validate(model, guard.scenario)
            fork = corrections.fork(model)
        except Exception as error:  # a model that cannot drive there is not guarded
            logger.warning("roll-back check of %s not run: %s", guard.name, error)
            with self._lock:
                slot.guard = None
            return
        with self._lock:
            slot.guard = dataclasses.replace(guard, model=fork, before=before,
                                             history_at=history_at, seen_at=seen_at)

    def _check_guard(self, slot: Slot, trained: bool) -> None:
        """After a batch: once a guarded correction's goal is done, drive the retrained model
        from the training starts and roll the correction back if it does worse (module
        docstring). Trainer thread; the lock is held only to read and write the slot."""
        with self._lock:
            guard = slot.guard
            if guard is None or (trained and slot.goal is not None):
                return  # nothing guarded, or its goal is still training
            if not trained or guard.before is None:  # failed, or done before it joined
                slot.guard = None
                self._changed()
                return
            model = slot.model
        try:
            after = self._validate(model, guard.scenario)
        except Exception as error:
            logger.warning("roll-back check of %s not run: %s", guard.name, error)
            after = guard.before
        back = after.worse_than(guard.before)
        with self._lock:
            retry, slot.retry = slot.retry, None
            if back and retry is not None:  # the fix held but broke starts: train on
                slot.goal = retry
                slot.budget = max(slot.budget, self.settings.correction_batch)
                self._changed()
                return
        published = self._publish(slot, guard.model) if back else None
        with self._lock:
            slot.verdicts[guard.ticket] = Verdict(guard.name, guard.ticket, slot.n,
                                                  len(after.runs), after.broken(guard.before),
                                                  back)
            if back:
                known = self._demos.get(slot.scenario, {})
                joined = [name for name in slot.seen[guard.seen_at:] if name != guard.name]
                slot.model, slot.published = guard.model, published
                slot.seen = slot.seen[:guard.seen_at]
                del slot.history[guard.history_at:]
                slot.rolled_back.append(guard.name)
                # demonstrations that joined with the correction join the old model again
                requeued = [Queued(name, known[name], guard.ticket) for name in joined
                            if name in known]
                slot.pending.extend(requeued)
                slot.budget = self.settings.iter_per_demo * len(requeued)
                logger.info("correction %s rolled back on N=%d of %r: it broke %d of %d "
                            "training starts", guard.name, slot.n, slot.scenario,
                            slot.verdicts[guard.ticket].broken, len(after.runs))
            slot.guard = None
            self._changed()

