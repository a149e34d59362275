"""Demonstrate: a person drives the robot tick by tick (docs/design.md §6); the episode is saved as a
``human`` demonstration. It ends by itself at the last waypoint or the horizon, then waits for
Finish (save) or Discard.

The recording in progress is kept on disk as a draft of its browser tab (:mod:`learch_app.drafts`)
after every command, so a reload does not lose it: the reloaded tab offers to resume it, and
a recording started meanwhile has a draft of its own. Changing Scenario or Start keeps the
recording as a draft. A saved
demonstration can be watched on a timeline (step, step back, scrub, play) without touching the
recording in progress.
"""

from __future__ import annotations

import dataclasses
import enum
import logging
import random
from typing import TYPE_CHECKING

from learch_app import drafts as _drafts
from learch_app.drafts import Draft, DraftStore
from learch_app.episodes.common import (Paced, Play, StartMode, Timeline, check_command,
                                 choose_start)
from learch_app.errors import AppError, RefusedCommand
from learch_app.locking import locked
from learch.core.scenario import Scenario
from learch.core.world import Position, World, initial_world, step
from learch.demos.files import Demonstration, now_iso

if TYPE_CHECKING:  # pragma: no cover
    from learch_app.store import AppState, DemoEntry

logger = logging.getLogger(__name__)


class DemoPhase(enum.Enum):
    RECORDING = "recording"
    ENDED = "ended"
    """The last waypoint or the horizon was reached: save or discard."""


@dataclasses.dataclass(frozen=True)
class Watched:
    """A saved demonstration being watched on the timeline."""

    name: str
    source: str
    worlds: tuple[World, ...]
    commands: tuple[str, ...]
    cursor: int | None = None

    @property
    def shown_index(self) -> int:
        last = len(self.worlds) - 1
        return last if self.cursor is None else min(self.cursor, last)


@dataclasses.dataclass(frozen=True)
class DemonstrateView:
    """The Demonstrate episode at one moment (what the page draws)."""

    scenario: Scenario
    start: Position
    start_mode: StartMode
    worlds: tuple[World, ...]
    commands: tuple[str, ...]
    phase: DemoPhase
    watching: Watched | None = None
    draft: Draft | None = None
    """The newest draft of this tab not resumed yet (offered to the person)."""
    play: Play = Play.PAUSED
    listed_start: int | None = None
    """The index in ``scenario.starts`` chosen in Start, if one of its listed starts was
    (``None``: ``start_mode`` decides)."""
    drafts_waiting: int = 0
    """How many drafts of this tab are waiting (``draft`` is the newest)."""

    @property
    def world(self) -> World:
        return self.worlds[-1]


class DemonstrateEpisode(Timeline, Paced):
    """A person drives the robot tick by tick; the episode is saved as a ``human`` demonstration."""

    def __init__(self, state: "AppState", scenario: str, seed: int = 0,
                 tab: str | None = None):
        """``tab``: the browser tab's id (:mod:`learch_app.drafts`); a fresh one if not given."""
        self._episode_init(state, scenario, seed)
        self.seed = seed
        self.drafts = DraftStore(state.data_dir, tab or _drafts.new_tab_id())
        self._draft_path = None
        """The draft file of the recording in progress (claimed), once it has a command."""
        self._closed = False
        self.listed_start: int | None = None
        self.offers: list = []
        self.watched: Watched | None = None
        self.restart()

    @locked
    def view(self) -> DemonstrateView:
        watching = None
        if self.watched is not None:
            watching = dataclasses.replace(self.watched, cursor=self.cursor)
        return DemonstrateView(self.scenario, self.start, self.start_mode, tuple(self.worlds),
                               tuple(self.commands), self.phase, watching, self.offer,
                               self.play, self.listed_start, len(self.offers))

    @property
    def offer(self) -> Draft | None:
        """The newest draft of the tab waiting to be resumed."""
        return self.offers[0][1] if self.offers else None

    @locked
    def restart(self, keep: bool = False) -> None:
        """A new recording; the one in progress is kept as a draft if ``keep``, else its
        draft goes."""
        if keep:
            self._release_own_draft()
        else:
            self._drop_own_draft()
        self.seed = self.rng.randrange(2**31)
        self.start = choose_start(self.scenario, self.start_mode, random.Random(self.seed))
        listed = self.listed_start
        if listed is not None and listed < len(self.scenario.starts):
            self.start = self.scenario.starts[listed]
        else:
            self.listed_start = None
        self.worlds: list[World] = [initial_world(self.scenario, self.start)]
        self.commands: list[str] = []
        self.phase = DemoPhase.RECORDING
        self.refresh_drafts()

    @locked
    def set_scenario(self, name: str) -> None:
        """Another scenario (from its first start, or random starts if chosen); the recording
        in progress stays a draft of the tab."""
        self.scenario = self.state.scenario(name)
        self.listed_start = None
        self.restart(keep=True)

    @locked
    def set_start_mode(self, mode: StartMode) -> None:
        """Another start; the recording in progress stays a draft of the tab."""
        self.start_mode, self.listed_start = mode, None
        self.restart(keep=True)

    @locked
    def set_listed_start(self, index: int) -> None:
        """Start at the scenario's listed start ``index`` (0 is the default start)."""
        if not 0 <= index < len(self.scenario.starts):
            raise RefusedCommand(f"{self.scenario.name} lists {len(self.scenario.starts)} "
                                 f"starts, not a start {index + 1}")
        self.start_mode, self.listed_start = StartMode.DEFAULT, index
        self.restart(keep=True)

    @property
    def world(self) -> World:
        return self.worlds[-1]

    def _check_recording(self) -> None:
        if self.watched is not None:
            raise RefusedCommand("you are watching a saved demonstration: press Back to "
                                 "recording first")

    @locked
    def command(self, command: str) -> World:
        """Advance one tick; the episode ends by itself at the last waypoint or the horizon."""
        self._check_recording()
        if self.phase is DemoPhase.ENDED:
            raise RefusedCommand("the episode is over: save it (Finish) or Discard it")
        self._play(command)
        self._keep_draft()
        return self.world

    def _play(self, command: str) -> None:
        check_command(self.world, command)
        self.worlds.append(step(self.world, command))
        self.commands.append(command)
        if self.world.over:
            self.phase = DemoPhase.ENDED

    @locked
    def undo(self) -> World:
        self._check_recording()
        if not self.commands:
            raise RefusedCommand("nothing to undo: the episode is at tick 0")
        self.commands.pop()
        self.worlds.pop()
        self.phase = DemoPhase.RECORDING
        self._keep_draft()
        return self.world

    @locked
    def finish(self) -> "DemoEntry":
        """Save the episode as a ``human`` demonstration and start a new one."""
        self._check_recording()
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
        self._check_recording()
        self.restart()

    # ------------------------------------------------------------------ the draft

    @locked
    def refresh_drafts(self) -> None:
        """Read the tab's drafts waiting to be resumed (those no live episode records into)."""
        self.offers = self.drafts.offers()

    def _keep_draft(self) -> None:
        """The recording as its own draft file (none at tick 0)."""
        if not self.commands:
            self._drop_own_draft()
            return
        if self._draft_path is None:
            path = self.drafts.new_path()
            while not _drafts.claim(path):
                path = self.drafts.new_path()
            self._draft_path = path
        self.drafts.save(self._draft_path, Draft(
            self.scenario.name, self.start, self.seed, self.start_mode.value,
            tuple(self.commands), now_iso()))
        if self._closed:  # a command queued before the tab went: the draft waits for it
            self._release_own_draft()

    def _drop_own_draft(self) -> None:
        if self._draft_path is not None:
            self.drafts.remove(self._draft_path)
            _drafts.release(self._draft_path)
            self._draft_path = None

    def _release_own_draft(self) -> None:
        """The recording's draft stays on disk, waiting for the tab to resume it."""
        if self._draft_path is not None:
            _drafts.release(self._draft_path)
            self._draft_path = None

    @locked
    def close(self) -> None:
        """The tab has gone: its recording stays a draft for the tab to resume."""
        self._closed = True
        self._release_own_draft()

    @locked
    def resume_draft(self) -> int:
        """Record on from the newest draft offered; returns the commands replayed. A
        recording in progress is kept as a draft."""
        self.refresh_drafts()
        if not self.offers:
            raise RefusedCommand("no draft to resume")
        self._check_recording()
        path, draft = self.offers[0]
        if draft.scenario not in self.state.scenario_names():
            raise AppError(f"the draft is of scenario {draft.scenario!r}, which is not "
                           f"bundled; it is kept in {path}")
        if not _drafts.claim(path):
            self.refresh_drafts()
            raise RefusedCommand("that draft is being recorded in another view of this tab")
        self._release_own_draft()
        self._draft_path = path
        self.scenario = self.state.scenario(draft.scenario)
        self.start_mode = StartMode(draft.start_mode) if draft.start_mode in \
            {m.value for m in StartMode} else StartMode.DEFAULT
        self.start, self.seed = draft.start, draft.seed
        self.listed_start = next((i for i, p in enumerate(self.scenario.starts)
                                  if tuple(p) == tuple(draft.start) and i > 0
                                  and self.start_mode is StartMode.DEFAULT), None)
        self.worlds, self.commands = [initial_world(self.scenario, self.start)], []
        self.phase = DemoPhase.RECORDING
        for command in draft.commands:
            try:
                self._play(command)
            except AppError as error:  # a draft written for another version of a scenario
                logger.warning("the draft stops at tick %d: %s", len(self.commands), error)
                break
        self.refresh_drafts()  # the file keeps every command until the person records on
        return len(self.commands)

    @locked
    def drop_draft(self, expected: Draft | None = None) -> Draft:
        """Delete the newest draft offered (its file); returns it. With ``expected`` (the
        draft the person was asked about), refused if the newest is another."""
        self.refresh_drafts()
        if not self.offers:
            raise RefusedCommand("no draft to drop")
        path, draft = self.offers[0]
        if expected is not None and draft != expected:
            raise RefusedCommand("the draft offered has changed: nothing dropped")
        if not _drafts.claim(path):
            self.refresh_drafts()
            raise RefusedCommand("that draft is being recorded in another view of this tab")
        self.drafts.remove(path)
        _drafts.release(path)
        self.refresh_drafts()
        return draft

    # ------------------------------------------------------------------ watching

    @locked
    def watch(self, name: str) -> None:
        """Watch the saved demonstration ``name`` on the timeline, from tick 0."""
        entry = next((e for e in self.state.entries() if e.name == name), None)
        if entry is None:
            raise AppError(f"no saved demonstration named {name!r}")
        demo = entry.demo
        self.watched = Watched(name, demo.source, tuple(demo.worlds()), tuple(demo.commands))
        self.cursor = 0
        self.play = Play.PAUSED

    @locked
    def stop_watching(self) -> None:
        if self.watched is None:
            raise RefusedCommand("not watching a saved demonstration")
        self.watched, self.cursor, self.play = None, None, Play.PAUSED

    def _last_index(self) -> int:
        return len(self.watched.worlds) - 1 if self.watched is not None else len(self.worlds) - 1

    def _check_scrub(self) -> None:
        if self.watched is None:
            raise RefusedCommand("the timeline is for watching a saved demonstration: Undo "
                                 "steps the recording back")

    @locked
    def forward(self) -> None:
        """One tick forward in the demonstration watched."""
        self._check_scrub()
        if not self._forward_recorded():
            self.play = Play.PAUSED
            raise RefusedCommand("at the last tick of the demonstration")

    @locked
    def toggle_play(self) -> None:
        self._check_scrub()
        if self.cursor is None:
            self.cursor = 0
        self.play = Play.PAUSED if self.play is Play.PLAYING else Play.PLAYING

    @locked
    def advance(self, now: float) -> bool:
        """Play the demonstration watched; ``True`` if a tick was shown."""
        if self.watched is None or not self.due(now):
            return False
        if not self._forward_recorded() or self.cursor is None:
            self.play = Play.PAUSED
        return True
