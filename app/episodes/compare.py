"""Compare: two policies drive the same scenario from the same start, side by side, replayed
at a chosen speed (docs/design.md §6), with live figures and an end-of-episode verdict per side.

Each side keeps every world it has played and, for a LEARCH policy, the N-step plan it chose
at each (:func:`~learch_app.episodes.common.plan_of`). A timeline (:class:`~learch_app.episodes.common.Timeline`)
steps back and scrubs over the ticks played; stepping forward from an earlier tick replays
the recorded ticks before new ones are played. Each side also says which model version plays
(:mod:`learch_app.provenance`), and how often a learned policy asked for help
(:class:`learch.teach.help.HelpMonitor`, checked before each of its ticks; Compare does not
pause for it).
"""

from __future__ import annotations

import dataclasses
import logging
from typing import TYPE_CHECKING

from learch_app.episodes.common import (Figures, Paced, Play, StartMode, Timeline,
                                 figures, plan_of)
from learch_app.locking import locked
from learch_app.policies import PolicyKey, PolicyKind, learch_key
from learch_app.provenance import Provenance, provenance
from learch.core.scenario import Scenario
from learch.core.world import World, initial_world, step
from learch.teach.help import HelpMonitor, HelpRequest

if TYPE_CHECKING:  # pragma: no cover
    from learch_app.store import AppState
    from learch.render.overlays import PlanOverlay

logger = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class SideView:
    """One side of the comparison at one moment."""

    key: PolicyKey
    has_policy: bool
    """``False`` while that model has not been trained yet."""
    worlds: tuple[World, ...]
    commands: tuple[str, ...]
    error: str
    """Why the policy stopped (it raised), or empty."""
    plans: tuple["PlanOverlay | None", ...] = ()
    """``plans[k]``: the plan chosen at ``worlds[k]`` (``None`` for other policies)."""
    provenance: Provenance | None = None
    asks: tuple[HelpRequest, ...] | None = None
    """The robot's requests for help so far (``None``: a policy that is not watched)."""

    @property
    def over(self) -> bool:
        return self.worlds[-1].over or not self.has_policy or bool(self.error)

    def figures(self) -> Figures:
        return figures(self.worlds)

    def at(self, index: int) -> "SideView":
        """This side as it was at world ``index`` (its last world once it has ended); an
        error shows only from the tick it happened."""
        k = max(0, min(index, len(self.worlds) - 1))
        error = self.error if k == len(self.worlds) - 1 else ""
        asks = None if self.asks is None else tuple(r for r in self.asks if r.tick < k)
        return dataclasses.replace(self, worlds=self.worlds[: k + 1],
                                   commands=self.commands[:k], error=error,
                                   plans=self.plans[: k + 1], asks=asks)

    @property
    def plan(self) -> "PlanOverlay | None":
        """The plan chosen at the last world of this view."""
        return self.plans[len(self.worlds) - 1] if len(self.plans) >= len(self.worlds) else None


@dataclasses.dataclass
class Side:
    """One side of the comparison: a policy and the episode it drives (live, under the
    episode's lock)."""

    key: PolicyKey
    policy: object | None
    worlds: list[World]
    commands: list[str] = dataclasses.field(default_factory=list)
    error: str = ""
    plans: list = dataclasses.field(default_factory=list)
    provenance: Provenance | None = None
    asks: list = dataclasses.field(default_factory=list)

    def __post_init__(self) -> None:
        self.replan()
        self.watch()

    def watch(self) -> None:
        """A help monitor for a learned policy (after a new snapshot of it)."""
        self.monitor = HelpMonitor(self.policy) if (
            self.key.learned and self.policy is not None) else None

    def replan(self) -> None:
        """The plans of every world so far (after a new snapshot of the policy)."""
        self.plans = [plan_of(self.policy, w) for w in self.worlds]

    @property
    def over(self) -> bool:
        return self.worlds[-1].over or self.policy is None or bool(self.error)

    def step(self) -> None:
        if self.over:
            return
        world = self.worlds[-1]
        try:
            request = self.monitor.check(world) if self.monitor is not None else None
            if request is not None:
                self.asks.append(request)
            command = self.policy.act(world)
            after = step(world, command)
        except Exception as error:  # a policy bug must not kill the replay; show it
            logger.exception("%s failed at tick %d", self.key.label, world.tick)
            self.error = f"{self.key.label} failed at tick {world.tick}: {error}"
            return
        self.worlds.append(after)
        self.commands.append(command)
        self.plans.append(plan_of(self.policy, after))

    def view(self) -> SideView:
        return SideView(self.key, self.policy is not None, tuple(self.worlds),
                        tuple(self.commands), self.error, tuple(self.plans), self.provenance,
                        tuple(self.asks) if self.monitor is not None else None)

    def figures(self) -> Figures:
        return figures(self.worlds)


@dataclasses.dataclass(frozen=True)
class CompareView:
    """The Compare episode at one moment (what the page draws)."""

    scenario: Scenario
    start_mode: StartMode
    sides: tuple[SideView, ...]
    play: Play
    speed: float
    cursor: int | None = None
    """The world shown (an index into the ticks played), ``None``: the latest."""
    listed_start: int | None = None
    """The scenario's listed start chosen in Start (``None``: ``start_mode`` decides)."""

    @property
    def last_index(self) -> int:
        return max(len(side.worlds) for side in self.sides) - 1

    @property
    def shown_index(self) -> int:
        return self.last_index if self.cursor is None else min(self.cursor, self.last_index)

    @property
    def shown(self) -> tuple[SideView, ...]:
        """Both sides at the tick shown."""
        return tuple(side.at(self.shown_index) for side in self.sides)

    @property
    def over(self) -> bool:
        return all(side.over for side in self.sides)

    @property
    def at_end(self) -> bool:
        """Both sides have ended and the latest tick is shown."""
        return self.over and self.shown_index == self.last_index


class CompareEpisode(Timeline, Paced):
    """Two policies drive the same scenario from the same start, side by side."""

    def __init__(self, state: "AppState", scenario: str, seed: int = 0,
                 left: PolicyKey = learch_key(1), right: PolicyKey = learch_key(5)):
        self._episode_init(state, scenario, seed)
        self.keys = [left, right]
        self.reset()

    @locked
    def view(self) -> CompareView:
        return CompareView(self.scenario, self.start_mode,
                           tuple(side.view() for side in self.sides), self.play, self.speed,
                           self.cursor, self.listed_start)

    def _last_index(self) -> int:
        return max(len(side.worlds) for side in self.sides) - 1

    def _side(self, key: PolicyKey, world: World) -> Side:
        policy = self.state.policy(self.scenario.name, key)
        return Side(key, policy, [world],
                    provenance=provenance(self.state, self.scenario.name, key, policy))

    @locked
    def reset(self, new_start: bool = False) -> None:
        """Both sides back to tick 0 with the current policies (fresh snapshots)."""
        if new_start:
            self.start = self._new_start()
        world = initial_world(self.scenario, self.start)
        self.sides = [self._side(key, world) for key in self.keys]
        self.play = Play.PAUSED
        self.cursor = None

    @locked
    def set_policy(self, index: int, key: PolicyKey) -> None:
        self.keys[index] = key
        self.reset()

    @locked
    def step(self) -> None:
        """One tick forward: the next recorded tick when an earlier one is shown, else both
        policies play one more."""
        if not self._forward_recorded():
            for side in self.sides:
                side.step()
        if self.over and self.cursor is None:
            self.play = Play.PAUSED

    @locked
    def toggle_play(self) -> None:
        if self.over and self.cursor is None:
            self.reset()
        self.play = Play.PAUSED if self.play is Play.PLAYING else Play.PLAYING

    @locked
    def advance(self, now: float) -> bool:
        """Step if playing and a tick is due; ``True`` if anything changed."""
        if not self.due(now):
            return False
        self.step()
        return True

    @property
    def over(self) -> bool:
        return all(side.over for side in self.sides)

    @locked
    def refresh_missing(self) -> bool:
        """Sides still at tick 0 take the latest snapshot of their policy (a model that was
        not trained yet, or a newer one); ``True`` if one changed."""
        changed = False
        for side in self.sides:
            if len(side.worlds) == 1 and side.key.kind is not PolicyKind.DEMONSTRATOR:
                policy = self.state.policy(self.scenario.name, side.key)
                if policy != side.policy:  # equal: built from the same snapshots
                    side.policy, side.error, changed = policy, "", True
                    side.provenance = provenance(self.state, self.scenario.name, side.key,
                                                 policy)
                    side.replan()
                    side.watch()
        return changed
