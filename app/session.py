"""One browser tab's episodes, without any viser (docs/design.md §6).

A :class:`Session` holds the episodes of one tab (:mod:`learch_app.episodes`) over the
:class:`~learch_app.store.AppState` every tab shares, knows which activity the page shows, routes the
keyboard to that activity only (a key never moves an episode you cannot see), paces
replays, and is the page's one way to the trainer (:meth:`Session.train_more` and the other
``train*`` methods). Each episode has its own lock: viser runs callbacks in a thread pool, and
the replay ticker also steps them.

Activities are named by their label (the page's list is :data:`learch_app.tabs.ACTIVITIES`).
An activity with an episode of its own registers it: :meth:`Session.pace` (replay ticks and
the one replay speed) and :meth:`Session.drive_keys` (the keyboard, while it is shown). The
three episodes below are registered so for Demonstrate, Compare and Correct.
"""

from __future__ import annotations

import enum
import time
from typing import Callable, Iterable

from learch_app.drafts import new_tab_id
from learch_app.episodes.compare import CompareEpisode
from learch_app.episodes.correct import CorrectEpisode, CorrectPhase
from learch_app.episodes.demonstrate import DemonstrateEpisode
from learch_app.errors import RefusedCommand
from learch_app.store import DEFAULT_SCENARIO, AppState


class Activity(str, enum.Enum):
    """The names of the four activities the session has episodes for (the value is the tab's
    label; a name is a plain string, so an activity of another module is named by its label)."""

    DEMONSTRATE = "Demonstrate"
    TRAIN = "Train"
    COMPARE = "Compare"
    CORRECT = "Correct"

    def __str__(self) -> str:
        return self.value

    __format__ = str.__format__


def _named(activity: str) -> str:
    """The :class:`Activity` member of a built-in label, else the label itself."""
    try:
        return Activity(activity)
    except ValueError:
        return str(activity)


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
        self.visible: str = Activity.DEMONSTRATE
        """The activity the page shows (its label); the keyboard drives it and nothing else."""
        self._paced: dict[str, tuple[object, Callable[[float], bool]]] = {}
        self._keys: dict[str, tuple[object, Callable[[], str | None]]] = {}
        self.pace(Activity.COMPARE, self.compare)
        self.pace(Activity.CORRECT, self.correct, self._advance_correct)
        self.pace(Activity.DEMONSTRATE, self.demonstrate)
        self.drive_keys(Activity.DEMONSTRATE, self.demonstrate)
        self.drive_keys(Activity.CORRECT, self.correct, lambda: None
                        if self.correct.phase is CorrectPhase.TAKEN_OVER else
                        "the keys drive the robot here once you press Take over")

    # ---------------------------------------------------------------- activities

    def pace(self, activity: str, episode, advance: Callable[[float], bool] | None = None) -> None:
        """``episode`` (with ``set_speed`` and ``advance(now) -> changed``) plays the replays of
        ``activity``: :meth:`advance` steps it, :meth:`set_replay_speed` sets its speed.
        ``advance``: another step than ``episode.advance``."""
        self._paced[_named(activity)] = (episode, advance or episode.advance)

    def _advance_correct(self, now: float) -> bool:
        """Correct's replay tick, then whether the model it waits for has been retrained."""
        changed = self.correct.advance(now)
        return bool(self.correct.poll() or changed)

    def drive_keys(self, activity: str, episode, refusal: Callable[[], str | None] = None) -> None:
        """While ``activity`` is shown the keys go to ``episode`` (its ``command`` and
        ``undo``), unless ``refusal()`` gives a reason not to."""
        self._keys[_named(activity)] = (episode, refusal or (lambda: None))

    def close(self) -> None:
        """The tab has gone: a recording in progress stays a draft of the tab."""
        self.demonstrate.close()

    def show(self, activity: str) -> None:
        self.visible = _named(activity)

    def _keys_drive(self) -> tuple[str, object]:
        """The keys drive the activity shown: Demonstrate, or Correct once taken over."""
        driven = self._keys.get(self.visible)
        if driven is None:
            names = " and ".join(self._keys)
            raise RefusedCommand(f"the keys drive the robot in {names}, not in {self.visible}")
        episode, refusal = driven
        reason = refusal()
        if reason:
            raise RefusedCommand(reason)
        return self.visible, episode

    def key_command(self, command: str) -> str:
        """A keyboard command for the activity shown; returns it (refused elsewhere)."""
        activity, episode = self._keys_drive()
        episode.command(command)
        return activity

    def key_undo(self) -> str:
        """The undo key: like :meth:`key_command`, for Undo."""
        activity, episode = self._keys_drive()
        episode.undo()
        return activity

    def set_replay_speed(self, speed: float) -> None:
        """One speed for every replay: Compare, Correct, a watched demonstration."""
        for episode, _ in self._paced.values():
            episode.set_speed(speed)

    def advance(self, now: float | None = None) -> dict[str, bool]:
        """Replay ticks that are due; whether each paced activity changed, by its name."""
        now = time.monotonic() if now is None else now
        return {activity: bool(step(now)) for activity, (_, step) in self._paced.items()}

    # ---------------------------------------------------------------- training

    def _trainer(self):
        return self.state.trainer

    def training_version(self) -> int:
        """Grows whenever the trainer published something the page shows."""
        return self._trainer().version

    def training_steps(self) -> tuple[int, ...]:
        """The N trained."""
        return self._trainer().steps()

    def set_training_steps(self, steps: Iterable[int]) -> None:
        """Train these N (each in 1..5) for every scenario from now on."""
        self._trainer().set_steps(steps)

    def training_paused(self) -> bool:
        return self._trainer().paused()

    def pause_training(self, paused: bool) -> None:
        self._trainer().set_paused(paused)

    def train_more(self, scenario: str) -> None:
        """More iterations for every N trained on ``scenario``."""
        self._trainer().train_more(scenario)

    def training_status(self, scenario: str) -> list:
        """Per N trained: what it has trained on (:class:`learch_app.slots.SlotStatus`)."""
        return self._trainer().status(scenario)

    def training_weight(self, demo) -> int:
        """How many copies of ``demo`` join training (a correction weighs more)."""
        return self._trainer().weight(demo)
