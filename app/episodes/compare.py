"""Compare: two policies drive the same scenario from the same start, side by side, replayed
at a chosen speed (DESIGN §6), with live figures and an end-of-episode verdict per side."""

from __future__ import annotations

import dataclasses
import logging
import random
import threading
from typing import TYPE_CHECKING

from app import text
from app.episodes.common import Figures, Paced, Play, StartMode, choose_start, figures
from app.locking import locked
from app.policies import PolicyKey, PolicyKind, learch_key
from learch.core.scenario import Scenario
from learch.core.world import World, initial_world, step

if TYPE_CHECKING:  # pragma: no cover
    from app.store import AppState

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

    @property
    def over(self) -> bool:
        return self.worlds[-1].over or not self.has_policy or bool(self.error)

    def figures(self) -> Figures:
        return figures(self.worlds, self.commands)


@dataclasses.dataclass
class Side:
    """One side of the comparison: a policy and the episode it drives (live, under the
    episode's lock)."""

    key: PolicyKey
    policy: object | None
    worlds: list[World]
    commands: list[str] = dataclasses.field(default_factory=list)
    error: str = ""

    @property
    def over(self) -> bool:
        return self.worlds[-1].over or self.policy is None or bool(self.error)

    def step(self) -> None:
        if self.over:
            return
        world = self.worlds[-1]
        try:
            command = self.policy.act(world)
            after = step(world, command)
        except Exception as error:  # a policy bug must not kill the replay; show it
            logger.exception("%s failed at tick %d", self.key.label, world.tick)
            self.error = f"{self.key.label} failed at tick {world.tick}: {error}"
            return
        self.worlds.append(after)
        self.commands.append(command)

    def view(self) -> SideView:
        return SideView(self.key, self.policy is not None, tuple(self.worlds),
                        tuple(self.commands), self.error)

    def figures(self) -> Figures:
        return figures(self.worlds, self.commands)


@dataclasses.dataclass(frozen=True)
class CompareView:
    """The Compare episode at one moment (what the page draws)."""

    scenario: Scenario
    start_mode: StartMode
    sides: tuple[SideView, ...]
    play: Play
    speed: float

    @property
    def over(self) -> bool:
        return all(side.over for side in self.sides)


class CompareEpisode(Paced):
    """Two policies drive the same scenario from the same start, side by side."""

    def __init__(self, state: "AppState", scenario: str, seed: int = 0,
                 left: PolicyKey = learch_key(1), right: PolicyKey = learch_key(5)):
        self._lock = threading.RLock()
        self.state = state
        self.rng = random.Random(seed)
        self.scenario = state.scenario(scenario)
        self.start_mode = StartMode.DEFAULT
        self.start = self.scenario.starts[0]
        self.keys = [left, right]
        self._pace_init()
        self.reset()

    @locked
    def view(self) -> CompareView:
        return CompareView(self.scenario, self.start_mode,
                           tuple(side.view() for side in self.sides), self.play, self.speed)

    @locked
    def reset(self, new_start: bool = False) -> None:
        """Both sides back to tick 0 with the current policies (fresh snapshots)."""
        if new_start:
            self.start = choose_start(self.scenario, self.start_mode, self.rng)
        world = initial_world(self.scenario, self.start)
        self.sides = [
            Side(key, self.state.policy(self.scenario.name, key), [world]) for key in self.keys
        ]
        self.play = Play.PAUSED

    @locked
    def set_policy(self, index: int, key: PolicyKey) -> None:
        self.keys[index] = key
        self.reset()

    @locked
    def step(self) -> None:
        for side in self.sides:
            side.step()
        if self.over:
            self.play = Play.PAUSED

    @locked
    def toggle_play(self) -> None:
        if self.over:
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
                if policy is not side.policy:
                    side.policy, side.error, changed = policy, "", True
        return changed

    def summary(self) -> str:
        """Markdown: the figures of both sides (an end-of-episode summary once both are over)."""
        return text.compare_summary(self.view())
