"""Did a correction's fix hold? (docs/design.md §8, "Fix rate".) The page's Correct, the trainer's
``fix`` goal (:mod:`learch.teach.corrections`) and the headless loop ask it here.

At take-over the model that drove is played on from the take-over world (:func:`run_on`) to
find the trouble it was heading for: the first avoidable collision or stall at or after the
take-over tick (:func:`learch.teach.help_scores.trouble_events`; a stall is trouble once the
robot has made no progress for ``STUCK_TICKS`` ticks). After the hand-back and the retrain,
the retrained model is replayed *from the start* and the same kind of trouble is looked for at
or after the take-over tick: none means the fix held. Both runs are deterministic (the worlds
and the policies are), so the page's verdict is reproducible.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

from learch.core.world import World, initial_world, step
from learch.learn.adaptive import AdaptivePolicy
from learch.teach.help_scores import STUCK_TICKS, trouble_events

LOOKAHEAD = 30
"""Ticks the old model is played on from the take-over tick to find its trouble."""
AFTER = STUCK_TICKS + 5
"""Ticks the replay goes on past the tick of the trouble (a stall needs ``STUCK_TICKS``)."""


@dataclasses.dataclass(frozen=True)
class Trouble:
    kind: str
    """``collision`` (avoidable) or ``stall``."""
    tick: int

    @property
    def words(self) -> str:
        if self.kind == "collision":
            return f"the avoidable collision at tick {self.tick}"
        return f"the stall at tick {self.tick} ({STUCK_TICKS} ticks without progress)"


@dataclasses.dataclass(frozen=True)
class FixCheck:
    """What the page says after a retrain: the trouble ahead at take-over, and whether the
    retrained model, replayed from the start, ran into it again."""

    takeover: int
    trouble: Trouble | None
    """The trouble the model was heading for (``None``: none within ``LOOKAHEAD`` ticks)."""
    recurred: Trouble | None
    """The same kind of trouble at or after the take-over tick in the replay."""
    replayed_to: int
    """The last tick of the replay."""
    seconds: float
    """Hand-back to retrained model, wall-clock."""

    @property
    def held(self) -> bool | None:
        """``True``/``False``; ``None`` when there was no trouble to fix."""
        if self.trouble is None:
            return None
        return self.recurred is None


@dataclasses.dataclass(frozen=True)
class FixTarget:
    """What the ``fix`` goal of a correction asks (:mod:`learch.teach.corrections`): replayed
    from ``start`` of ``scenario``, the model no longer runs into ``trouble`` (the trouble the
    model before the correction was heading for at the take-over tick)."""

    scenario: object
    start: object
    takeover: int
    trouble: Trouble

    def holds(self, policy) -> bool:
        """Whether ``policy``, replayed from the start, keeps clear of the trouble
        (:func:`check_fix`)."""
        return check_fix(policy, self.scenario, self.start, self.takeover, self.trouble,
                         0.0).held is not False


def run_on(policy, worlds: Sequence[World], until: int) -> list[World]:
    """``worlds`` (one episode's first ticks) played on by ``policy`` to tick ``until`` or the
    end; the policy is shown every world first, so one that keeps a history (the adaptive
    policy) acts as it did."""
    worlds = list(worlds)
    if isinstance(policy, AdaptivePolicy):  # the others act on the world alone
        for world in worlds[:-1]:
            policy.act(world)
    world = worlds[-1]
    while not world.over and world.tick < until:
        world = step(world, policy.act(world))
        worlds.append(world)
    return worlds


def first_trouble(worlds: Sequence[World], since: int, kind: str | None = None
                  ) -> Trouble | None:
    """The first trouble event at or after tick ``since`` (of ``kind`` if given)."""
    events, _ = trouble_events(worlds)
    for tick, found in events:
        if tick >= since and (kind is None or found == kind):
            return Trouble(found, tick)
    return None


def trouble_ahead(policy, worlds: Sequence[World]) -> Trouble | None:
    """The trouble ``policy`` heads for from the last of ``worlds`` (the take-over world)."""
    takeover = worlds[-1].tick
    return first_trouble(run_on(policy, worlds, takeover + LOOKAHEAD), takeover)


def check_fix(policy, scenario, start, takeover: int, trouble: Trouble | None,
              seconds: float) -> FixCheck:
    """Replay ``policy`` (the retrained one) from the start and look for ``trouble`` again."""
    until = (trouble.tick if trouble is not None else takeover) + AFTER
    replay = run_on(policy, [initial_world(scenario, start)], until)
    recurred = None
    if trouble is not None:
        recurred = first_trouble(replay, takeover, trouble.kind)
    return FixCheck(takeover, trouble, recurred, replay[-1].tick, seconds)


__all__ = ["AFTER", "LOOKAHEAD", "FixCheck", "FixTarget", "Trouble", "check_fix", "first_trouble",
           "run_on", "trouble_ahead"]
