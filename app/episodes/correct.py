"""Correct: a LEARCH model drives; the person takes over, drives, and hands back; the stretch
is saved as a ``correction`` demonstration and the model retrains (docs/design.md §6).

A correction shorter than the model's N: the trainer needs N demonstrated commands from the
take-over tick to make even one instance, so at hand-back the model's own next commands are
appended until the demonstrated stretch has N commands (the page says so). This is what would
happen anyway after hand-back: the model drives on from where the person left it.

While the model drives, a timeline steps back and scrubs over the ticks played (taking over
at an earlier tick drops the ticks after it: the person rewrites what follows). The model may
not be changed, nor the scenario or the start, while the person has taken over or the
correction is retraining: that would drop the correction silently, so it is refused.

The trainer weighs a correction as ``TrainSettings.correction_weight`` copies and trains the
corrected model until its goal holds (``TrainSettings.correction_goal``, by default ``fix``:
replayed from the start, it keeps clear of the trouble the old model was heading for; the
person's first command where none was ahead), or ``correction_iter`` iterations pass; :meth:`CorrectEpisode.poll` then shows the old and the
new command, how long the retrain took, and whether the fix held (:mod:`learch.teach.fix`:
the retrained model replayed from the start no longer runs into the trouble the old one was
heading for at the take-over).

**The robot asks for help** (docs/design.md §8, :mod:`learch.teach.help`): before each tick the model
drives, a :class:`~learch.teach.help.HelpMonitor` looks at what it is about to do; when a
reason fires, play pauses at that tick and the page says why (``asking``). ``Take over``
there saves the correction with ``takeover_reason`` ``asked:<reason>`` (a take-over the
person chose is ``chosen``); ``Go on`` (or Step, or Play) declines, and the decline is
counted. The monitor starts afresh at each reset and after each retrain.

**Roll-back** (:mod:`learch_app.trainer`): once the retrain is done the trainer has driven the
retrained model from the scenario's training starts; a correction that broke them is rolled
back (the model is as it was) and the page says so ("this correction broke 2 of 3 training
starts: rolled back"); :meth:`CorrectEpisode.keep` trains on it anyway (the person's call).
"""

from __future__ import annotations

import dataclasses
import enum
import time
from typing import TYPE_CHECKING

from learch_app.episodes.common import (Paced, Play, StartMode, Timeline, check_command,
                                 plan_of)
from learch.teach.fix import FixCheck, Trouble, check_fix, trouble_ahead
from learch_app.errors import AppError, RefusedCommand
from learch_app.locking import locked
from learch_app.policies import PolicyKey, acting_horizon, command_of, learch_key
from learch_app.provenance import Provenance, provenance
from learch_app.slots import Goal
from learch.core.scenario import Scenario
from learch.core.world import World, initial_world, step
from learch.demos.files import Demonstration, now_iso
from learch.teach.corrections import correction_goal
from learch.teach.help import HelpMonitor, HelpRequest

if TYPE_CHECKING:  # pragma: no cover
    from learch_app.store import AppState, DemoEntry
    from learch.render.overlays import PlanOverlay


class CorrectPhase(enum.Enum):
    DRIVING = "driving"
    """The model drives (playing or paused)."""
    TAKEN_OVER = "taken over"
    """The person drives with the command buttons."""
    RETRAINING = "retraining"
    """The correction was saved; the trainer is running its iterations."""
    RETRAINED = "retrained"
    """The retrained model's command at the take-over tick is shown next to the old one."""


MODEL_DRIVES = (CorrectPhase.DRIVING, CorrectPhase.RETRAINED)


class Say(enum.Enum):
    """What the panel says after an action, as data (the page words it:
    :func:`learch_app.text.correct_message`)."""

    NO_MODEL = "no model"  # args: the policy's label
    ASKING = "asking"  # the help request
    DECLINED = "declined"  # the help request, requests declined
    REFUSED = "refused"  # the refusal's own line
    TAKEN_OVER = "taken over"  # tick, the model's command, why
    HANDED_BACK = "handed back"  # file name, tick, commands taken, N, commands appended
    RETRAINED = "retrained"  # the Retrained record
    ROLLED_BACK = "rolled back"  # the trainer's verdict, seconds of retraining
    KEPT = "kept"  # the trainer's verdict (Keep correction)


@dataclasses.dataclass(frozen=True)
class Message:
    """One :class:`Say` and its values."""

    say: Say
    args: tuple = ()


@dataclasses.dataclass(frozen=True)
class Retrained:
    """The outcome of a correction, shown on the page."""

    tick: int
    human: str
    """The person's first command at the take-over tick."""
    before: str
    """The model's command at that tick before retraining."""
    after: str | None = None
    """The retrained model's command there (``None`` while training)."""


@dataclasses.dataclass(frozen=True)
class CorrectView:
    """The Correct episode at one moment (what the page draws)."""

    scenario: Scenario
    start_mode: StartMode
    key: PolicyKey
    phase: CorrectPhase
    play: Play
    speed: float
    worlds: tuple[World, ...]
    commands: tuple[str, ...]
    takeover: int | None
    before: str | None
    message: Message | None
    retrained: Retrained | None
    has_policy: bool
    cursor: int | None = None
    """The world shown (an index into ``worlds``), ``None``: the latest."""
    plan: "PlanOverlay | None" = None
    """The model's plan at the world shown (while the model drives)."""
    provenance: Provenance | None = None
    asking: HelpRequest | None = None
    """The robot asks for help at the latest tick (play paused there)."""
    asked: int = 0
    """How often the robot asked in this episode."""
    declined: int = 0
    """How often the person answered ``Go on``."""
    fix: FixCheck | None = None
    """After a retrain: whether the fix held, and how long the retrain took."""
    verdict: object | None = None
    """After a retrain: the roll-back check (:class:`learch_app.slots.Verdict`), if it ran."""
    listed_start: int | None = None
    """The scenario's listed start chosen in Start (``None``: ``start_mode`` decides)."""
    retraining: object | None = None
    """While retraining: the trainer's status of the model learning the correction
    (:class:`learch_app.slots.SlotStatus`; ``None`` before the trainer has one)."""

    @property
    def world(self) -> World:
        return self.worlds[-1]

    @property
    def shown_index(self) -> int:
        last = len(self.worlds) - 1
        return last if self.cursor is None else min(self.cursor, last)

    @property
    def shown(self) -> World:
        return self.worlds[self.shown_index]


class CorrectEpisode(Timeline, Paced):
    """A LEARCH model drives; the person takes over and hands back; see the module docstring."""

    def __init__(self, state: "AppState", scenario: str, seed: int = 0,
                 key: PolicyKey = learch_key(5)):
        self._episode_init(state, scenario, seed)
        self.key = key
        self.message: Message | None = None
        self.retrained: Retrained | None = None
        self.ticket: int | None = None
        self.reset()

    @locked
    def view(self) -> CorrectView:
        return CorrectView(
            scenario=self.scenario, start_mode=self.start_mode, key=self.key, phase=self.phase,
            play=self.play, speed=self.speed, worlds=tuple(self.worlds),
            commands=tuple(self.commands), takeover=self.takeover, before=self.before,
            message=self.message, retrained=self.retrained, has_policy=self.policy is not None,
            cursor=self.cursor, plan=self._plan(), provenance=self.provenance,
            asking=self.asking, asked=self.asked, declined=self.declined, fix=self.fix,
            verdict=self.verdict, listed_start=self.listed_start,
            retraining=self._retraining(),
        )

    def _retraining(self):
        """The trainer's status of the model learning the correction (while retraining)."""
        trainer = self.state.trainer
        if self.phase is not CorrectPhase.RETRAINING or trainer is None:
            return None
        return next((s for s in trainer.status(self.scenario.name)
                     if s.n == self.corrected_n), None)

    def _plan(self) -> "PlanOverlay | None":
        """The model's plan at the world shown, while it drives (cached per world)."""
        if self.phase not in MODEL_DRIVES:
            return None
        world = self.worlds[self.shown_index()]
        cached = self._plans.get(id(world))
        if cached is None or cached[0] is not world or cached[1] is not self.policy:
            cached = (world, self.policy, plan_of(self.policy, world))
            self._plans[id(world)] = cached
        return cached[2]

    def _last_index(self) -> int:
        return len(self.worlds) - 1

    def _check_scrub(self) -> None:
        if self.phase not in MODEL_DRIVES:
            raise RefusedCommand("the timeline moves while the model drives: hand back first"
                                 if self.phase is CorrectPhase.TAKEN_OVER
                                 else "wait for retraining to finish")

    def _check_not_correcting(self, what: str) -> None:
        if self.phase is CorrectPhase.TAKEN_OVER:
            raise RefusedCommand(f"you have taken over: hand back (or Reset episode) before "
                                 f"changing the {what}")
        if self.phase is CorrectPhase.RETRAINING:
            raise RefusedCommand(f"your correction is retraining: wait for it before changing "
                                 f"the {what}")

    @locked
    def set_scenario(self, name: str) -> None:
        self._check_not_correcting("scenario")
        super().set_scenario(name)

    @locked
    def set_start_mode(self, mode: StartMode) -> None:
        self._check_not_correcting("start")
        super().set_start_mode(mode)

    @locked
    def reset(self, new_start: bool = False) -> None:
        if new_start:
            self.start = self._new_start()
        self._take_policy()
        self._plans: dict = {}
        self.cursor = None
        self.worlds: list[World] = [initial_world(self.scenario, self.start)]
        self.commands: list[str] = []
        self.takeover: int | None = None
        self.corrected_n = self.key.n
        """The N of the model the correction is for (the one that acted at the take-over)."""
        self.before: str | None = None
        self.phase = CorrectPhase.DRIVING
        self.play = Play.PAUSED
        self.retrained = None
        self.ticket = None
        self.asking: HelpRequest | None = None
        self.asked = self.declined = 0
        self.takeover_reason = "chosen"
        self.trouble: Trouble | None = None
        self.fix: FixCheck | None = None
        self.verdict = None
        self.goal: Goal | None = None
        self.message = self._missing()

    def _take_policy(self) -> None:
        """The latest snapshot of the model, its provenance, and a help monitor for it."""
        self.policy = self.state.policy(self.scenario.name, self.key)
        self.provenance = provenance(self.state, self.scenario.name, self.key, self.policy)
        self.monitor = HelpMonitor(self.policy) if self.policy is not None else None

    @locked
    def set_model(self, key: PolicyKey) -> None:
        if not key.learned:
            raise AppError("only a LEARCH model can be corrected")
        if key == self.key:
            return
        self._check_not_correcting("model")
        self.key = key
        self.reset()

    @property
    def world(self) -> World:
        return self.worlds[-1]

    @locked
    def step(self) -> None:
        """The model takes one tick (while driving)."""
        if self.phase not in MODEL_DRIVES:
            raise RefusedCommand("the model is not driving: hand back first")
        if self._forward_recorded():
            return
        if self.policy is None:
            self._take_policy()
            if self.policy is None:
                raise RefusedCommand(f"{self.key.label} has no trained model yet")
        if self.world.over:
            self.play = Play.PAUSED
            return
        if self.asking is not None:  # Step (or Play) while the robot asks: declined
            self._decline()
        elif self._asks():
            return
        self._model_tick()
        if self.world.over:
            self.play = Play.PAUSED

    def _asks(self) -> bool:
        """Whether the robot asks for help at the latest world (play pauses there)."""
        request = self.monitor.check(self.world) if self.monitor is not None else None
        if request is None:
            return False
        self.asking = request
        self.asked += 1
        self._resume = self.play is Play.PLAYING
        self.play = Play.PAUSED
        self.message = Message(Say.ASKING, (request,))
        return True

    def _decline(self) -> None:
        self.declined += 1
        self.message = Message(Say.DECLINED, (self.asking, self.declined))
        self.asking = None

    @locked
    def go_on(self) -> None:
        """Decline the robot's request: it drives on (and plays on if it was playing)."""
        if self.asking is None:
            raise RefusedCommand("the robot has not asked for help")
        resume = self._resume
        self.step()
        if resume and not self.world.over:
            self.play = Play.PLAYING

    def _model_tick(self) -> None:
        command = self.policy.act(self.world)
        self.worlds.append(step(self.world, command))
        self.commands.append(command)

    @locked
    def toggle_play(self) -> None:
        if self.phase not in MODEL_DRIVES:
            raise RefusedCommand("the model is not driving: hand back first")
        self.play = Play.PAUSED if self.play is Play.PLAYING else Play.PLAYING

    @locked
    def advance(self, now: float) -> bool:
        if self.phase not in MODEL_DRIVES or not self.due(now):
            return False
        try:
            self.step()
        except AppError as error:
            self.play = Play.PAUSED
            self.message = Message(Say.REFUSED, (str(error),))
        return True

    @locked
    def refresh_missing(self) -> bool:
        """At tick 0 while driving, take the latest snapshot of the model; ``True`` if new."""
        if self.phase is not CorrectPhase.DRIVING or self.commands:
            return False
        if self.state.policy(self.scenario.name, self.key) == self.policy:
            return False
        self._take_policy()
        self.message = self._missing()
        return True

    def _missing(self) -> Message | None:
        """Nothing to say, or that the model has not been trained yet."""
        return None if self.policy is not None else Message(Say.NO_MODEL, (self.key.label,))

    @locked
    def take_over(self) -> None:
        """Pause the model; from this tick the person drives."""
        if self.phase not in MODEL_DRIVES:
            raise RefusedCommand("already taken over" if self.phase is CorrectPhase.TAKEN_OVER
                                 else "wait for retraining to finish")
        if self.policy is None:
            raise RefusedCommand(f"{self.key.label} has no trained model yet")
        shown = self.shown_index()
        if self.worlds[shown].over:
            raise RefusedCommand("the episode is over: Reset to start again")
        asked = self.asking is not None and self.asking.tick == self.worlds[shown].tick
        self.takeover_reason = f"asked:{self.asking.reason}" if asked else "chosen"
        self.asking = None
        self.trouble = trouble_ahead(self._fresh_policy() or self.policy,
                                     self.worlds[:shown + 1])
        self.fix = None
        del self.worlds[shown + 1:]  # taking over at an earlier tick rewrites what follows
        del self.commands[shown:]
        self.cursor = None
        self.play = Play.PAUSED
        self.phase = CorrectPhase.TAKEN_OVER
        self.takeover = len(self.commands)
        self.before = self.policy.act(self.world)
        self.corrected_n = acting_horizon(self.policy, self.key)
        self.retrained = None
        self.message = Message(Say.TAKEN_OVER, (self.takeover, self.before,
                                                self.takeover_reason))

    def _fresh_policy(self):
        """Another copy of the policy driving (one whose history a replay may change)."""
        return self.state.policy(self.scenario.name, self.key)

    @locked
    def command(self, command: str) -> None:
        if self.phase is not CorrectPhase.TAKEN_OVER:
            raise RefusedCommand("press Take over first")
        check_command(self.world, command)
        self.worlds.append(step(self.world, command))
        self.commands.append(command)

    @locked
    def undo(self) -> None:
        if self.phase is not CorrectPhase.TAKEN_OVER or len(self.commands) <= self.takeover:
            raise RefusedCommand("nothing of yours to undo")
        self.commands.pop()
        self.worlds.pop()

    @locked
    def hand_back(self) -> "DemoEntry":
        """Save the correction (extended by the model to N commands if shorter) and retrain."""
        if self.phase is not CorrectPhase.TAKEN_OVER:
            raise RefusedCommand("press Take over first")
        taken = len(self.commands) - self.takeover
        if taken == 0:
            raise RefusedCommand("give at least one command before handing back")
        n = self.corrected_n
        extended = 0
        while len(self.commands) - self.takeover < n and not self.world.over:
            self._model_tick()
            extended += 1
        demo = Demonstration(
            scenario=self.scenario,
            start=self.start,
            commands=tuple(self.commands),
            source="correction",
            created=now_iso(),
            instances_from=self.takeover,
            handback=self.takeover + taken,  # the model's extension is not the teacher's effort
            takeover_reason=self.takeover_reason,
        )
        human = self.commands[self.takeover]
        self.goal = correction_goal(demo, n, self.worlds, self.trouble)
        entry = self.state.save(demo, goal=self.goal)
        self.ticket = entry.ticket
        self.verdict = None
        self.retrained = Retrained(tick=self.takeover, human=human, before=self.before)
        self.phase = CorrectPhase.RETRAINING
        self._handed = time.monotonic()
        self.message = Message(Say.HANDED_BACK, (entry.name, self.takeover, taken, n, extended))
        return entry

    @locked
    def poll(self) -> bool:
        """While retraining: once the trainer has finished, show the new command. ``True`` if
        the phase changed."""
        if self.phase is not CorrectPhase.RETRAINING:
            return False
        trainer = self.state.trainer
        if trainer is not None and not trainer.done(self.scenario.name, self.corrected_n,
                                                    self.ticket):
            return False
        policy = self.state.policy(self.scenario.name, self.key)
        if policy is None:
            return False
        seconds = time.monotonic() - self._handed
        self._take_policy()
        verdict = getattr(trainer, "verdict", None)
        self.verdict = verdict(self.scenario.name, self.corrected_n, self.ticket) \
            if verdict is not None else None
        after = command_of(policy, self.worlds[self.takeover], self.corrected_n)
        self.retrained = dataclasses.replace(self.retrained, after=after)
        if self.verdict is not None and self.verdict.rolled_back:
            self.fix = None  # the model is the one before the correction
            self.message = Message(Say.ROLLED_BACK, (self.verdict, seconds))
        else:
            self.fix = check_fix(self._fresh_policy() or policy, self.scenario, self.start,
                                 self.takeover, self.trouble, seconds)
            self.message = Message(Say.RETRAINED, (self.retrained,))
        # Back to the take-over tick: the retrained model drives from the same world.
        del self.worlds[self.takeover + 1:]
        del self.commands[self.takeover:]
        self.monitor.reset(self.world)
        self.phase = CorrectPhase.RETRAINED
        return True

    @locked
    def keep(self) -> None:
        """Train on a rolled-back correction anyway (unguarded); the page waits for it as
        after a hand-back."""
        if self.phase is not CorrectPhase.RETRAINED or self.verdict is None \
                or not self.verdict.rolled_back:
            raise RefusedCommand("no correction of yours was rolled back")
        trainer = self.state.trainer
        try:
            self.ticket = trainer.keep(self.scenario.name, self.verdict.name, goal=self.goal)
        except KeyError as error:
            raise RefusedCommand(str(error.args[0])) from None
        self.message = Message(Say.KEPT, (self.verdict,))
        self.verdict = None
        self.retrained = dataclasses.replace(self.retrained, after=None)
        self.phase = CorrectPhase.RETRAINING
        self.play = Play.PAUSED
        self._handed = time.monotonic()
