"""Demonstrate: a person drives the robot tick by tick (DESIGN §6); the episode is saved as a
``human`` demonstration. It ends by itself at the last waypoint or the horizon, then waits for
Finish (save) or Discard."""

from __future__ import annotations

import dataclasses
import enum
import random
import threading
from typing import TYPE_CHECKING

from app.episodes.common import StartMode, check_command, choose_start
from app.errors import RefusedCommand
from app.locking import locked
from learch.core.scenario import Scenario
from learch.core.world import Position, World, initial_world, step
from learch.demos.files import Demonstration, now_iso

if TYPE_CHECKING:  # pragma: no cover
    from app.store import AppState, DemoEntry


class DemoPhase(enum.Enum):
    RECORDING = "recording"
    ENDED = "ended"
    """The last waypoint or the horizon was reached: save or discard."""


@dataclasses.dataclass(frozen=True)
class DemonstrateView:
    """The Demonstrate episode at one moment (what the page draws)."""

    scenario: Scenario
    start: Position
    start_mode: StartMode
    worlds: tuple[World, ...]
    commands: tuple[str, ...]
    phase: DemoPhase

    @property
    def world(self) -> World:
        return self.worlds[-1]


class DemonstrateEpisode:
    """A person drives the robot tick by tick; the episode is saved as a ``human`` demonstration."""

    def __init__(self, state: "AppState", scenario: str, seed: int = 0):
        self._lock = threading.RLock()
        self.state = state
        self.rng = random.Random(seed)
        self.start_mode = StartMode.DEFAULT
        self.scenario = state.scenario(scenario)
        self.seed = seed
        self.restart()

    @locked
    def view(self) -> DemonstrateView:
        return DemonstrateView(self.scenario, self.start, self.start_mode, tuple(self.worlds),
                               tuple(self.commands), self.phase)

    @locked
    def restart(self) -> None:
        self.seed = self.rng.randrange(2**31)
        self.start = choose_start(self.scenario, self.start_mode, random.Random(self.seed))
        self.worlds: list[World] = [initial_world(self.scenario, self.start)]
        self.commands: list[str] = []
        self.phase = DemoPhase.RECORDING

    @locked
    def set_scenario(self, name: str) -> None:
        self.scenario = self.state.scenario(name)
        self.restart()

    @locked
    def set_start_mode(self, mode: StartMode) -> None:
        self.start_mode = mode
        self.restart()

    @property
    def world(self) -> World:
        return self.worlds[-1]

    @locked
    def command(self, command: str) -> World:
        """Advance one tick; the episode ends by itself at the last waypoint or the horizon."""
        if self.phase is DemoPhase.ENDED:
            raise RefusedCommand("the episode is over: save it (Finish) or Discard it")
        check_command(self.world, command)
        self.worlds.append(step(self.world, command))
        self.commands.append(command)
        if self.world.over:
            self.phase = DemoPhase.ENDED
        return self.world

    @locked
    def undo(self) -> World:
        if not self.commands:
            raise RefusedCommand("nothing to undo: the episode is at tick 0")
        self.commands.pop()
        self.worlds.pop()
        self.phase = DemoPhase.RECORDING
        return self.world

    @locked
    def finish(self) -> "DemoEntry":
        """Save the episode as a ``human`` demonstration and start a new one."""
        if not self.commands:
            raise RefusedCommand("nothing to save: give at least one command first")
        demo = Demonstration(
            scenario=self.scenario,
            start=self.start,
            commands=tuple(self.commands),
            source="human",
            seed=self.seed,
            created=now_iso(),
        )
        entry = self.state.save(demo)
        self.restart()
        return entry

    @locked
    def discard(self) -> None:
        self.restart()
