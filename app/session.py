"""One browser tab's episodes, without any viser (docs/design.md §6).

A :class:`Session` holds the three episodes of one tab (:mod:`learch_app.episodes`) over the
:class:`~learch_app.store.AppState` every tab shares, knows which activity the page shows, routes the
keyboard to that activity only (a key never moves an episode you cannot see), and paces
replays. Each episode has its own lock: viser runs callbacks in a thread pool, and
the replay ticker also steps them.
"""

from __future__ import annotations

import enum
import time

from learch_app.drafts import new_tab_id
from learch_app.episodes.compare import CompareEpisode
from learch_app.episodes.correct import CorrectEpisode, CorrectPhase
from learch_app.episodes.demonstrate import DemonstrateEpisode
from learch_app.errors import RefusedCommand
from learch_app.store import DEFAULT_SCENARIO, AppState


class Activity(enum.Enum):
    """The four activities, one tab each; the value is the tab's label."""

    DEMONSTRATE = "Demonstrate"
    TRAIN = "Train"
    COMPARE = "Compare"
    CORRECT = "Correct"


class Session:
    """Everything one browser tab has in progress; knows nothing of viser."""

    def __init__(self, state: AppState, scenario: str | None = None, seed: int = 0,
                 tab: str | None = None):
        """``tab``: the browser tab's id, which its drafts are kept under (:mod:`learch_app.drafts`);
        a fresh one if not given."""
        names = state.scenario_names()
        if scenario is None:
            scenario = DEFAULT_SCENARIO if DEFAULT_SCENARIO in names else names[0]
        self.state = state
        self.tab = tab or new_tab_id()
        self.demonstrate = DemonstrateEpisode(state, scenario, seed, tab=self.tab)
        self.compare = CompareEpisode(state, scenario, seed + 1)
        self.correct = CorrectEpisode(state, scenario, seed + 2)
        self.visible = Activity.DEMONSTRATE
        """The activity the page shows; the keyboard drives it and nothing else."""

    def close(self) -> None:
        """The tab has gone: a recording in progress stays a draft of the tab."""
        self.demonstrate.close()

    def show(self, activity: Activity) -> None:
        self.visible = activity

    def _keys_drive(self) -> Activity:
        """The keys drive the activity shown: Demonstrate, or Correct once taken over."""
        if self.visible is Activity.DEMONSTRATE:
            return Activity.DEMONSTRATE
        if self.visible is Activity.CORRECT:
            if self.correct.phase is not CorrectPhase.TAKEN_OVER:
                raise RefusedCommand("the keys drive the robot here once you press Take over")
            return Activity.CORRECT
        raise RefusedCommand(f"the keys drive the robot in Demonstrate and Correct, not in "
                             f"{self.visible.value}")

    def key_command(self, command: str) -> Activity:
        """A keyboard command for the activity shown; returns it (refused elsewhere)."""
        activity = self._keys_drive()
        if activity is Activity.CORRECT:
            self.correct.command(command)
        else:
            self.demonstrate.command(command)
        return activity

    def key_undo(self) -> Activity:
        """The undo key: like :meth:`key_command`, for Undo."""
        activity = self._keys_drive()
        if activity is Activity.CORRECT:
            self.correct.undo()
        else:
            self.demonstrate.undo()
        return activity

    def set_replay_speed(self, speed: float) -> None:
        """One speed for every replay: Compare, Correct, a watched demonstration."""
        self.compare.set_speed(speed)
        self.correct.set_speed(speed)
        self.demonstrate.set_speed(speed)

    def advance(self, now: float | None = None) -> tuple[bool, bool, bool]:
        """Replay ticks that are due; ``(compare, correct, demonstrate changed)``."""
        now = time.monotonic() if now is None else now
        compare = self.compare.advance(now)
        correct = self.correct.advance(now)
        correct = self.correct.poll() or correct
        return compare, correct, self.demonstrate.advance(now)
