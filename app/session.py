"""What the app remembers, without any viser (DESIGN §6).

* :class:`AppState`: one per server, shared by every browser tab: the data folder (saved
  demonstrations, models), the scenarios, the :class:`~app.trainer.Trainer`. A lock guards it,
  and ``version`` grows at every change of the saved data so that pages know to refresh.
* :class:`Session`: one per browser tab, the episodes in progress on its four activities:
  :class:`DemonstrateEpisode`, :class:`CompareEpisode`, :class:`CorrectEpisode`. Each has its
  own lock: viser runs callbacks in a thread pool, and a replay ticker also steps them.

User mistakes (an invalid command, a bad upload) raise :class:`AppError` subclasses (a
:class:`learch.core.errors.UserError`) whose one-line message the page shows as a notification;
a refused action changes nothing.

Data folder layout (everything the app writes lives under it)::

    <data>/demonstrations/   one file per demonstration (learch.demos.files)
    <data>/models/<scenario>/  learch-n<N>.json + its .state.json, baseline.json
"""

from __future__ import annotations

import collections
import dataclasses
import enum
import functools
import random
import re
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Sequence

from learch.demos import files as demos_io
from learch.demos.files import Demonstration, now_iso
from learch.core.errors import UserError
from learch.evaluation.episodes import DEFAULT_STUCK_TICKS, count_direction_changes, longest_stall
from learch.core.scenario import Scenario, bundled_names, load_scenario
from learch.core.world import COMMANDS, Position, World, initial_world, step, valid_commands

if TYPE_CHECKING:  # pragma: no cover
    from app.trainer import Goal, Trainer

DEFAULT_SCENARIO = "complex"
MAX_UPLOAD_BYTES = 2_000_000
DEFAULT_SPEED = 8.0
"""Replay speed in ticks per second."""


class AppError(UserError):
    """A refused action; its one-line message is shown on the page."""


class RefusedCommand(AppError):
    """A command the robot may not take now (into an obstacle, off the map, or not allowed)."""


class UploadError(AppError):
    """An uploaded file that is not a valid demonstration."""


class StartMode(enum.Enum):
    DEFAULT = "default"
    RANDOM = "random"


class DemoPhase(enum.Enum):
    RECORDING = "recording"
    ENDED = "ended"
    """The last waypoint or the horizon was reached: save or discard."""


class Play(enum.Enum):
    PAUSED = "paused"
    PLAYING = "playing"


class CorrectPhase(enum.Enum):
    DRIVING = "driving"
    """The model drives (playing or paused)."""
    TAKEN_OVER = "taken over"
    """The person drives with the command buttons."""
    RETRAINING = "retraining"
    """The correction was saved; the trainer is running its iterations."""
    RETRAINED = "retrained"
    """The retrained model's command at the take-over tick is shown next to the old one."""


class PolicyKind(enum.Enum):
    LEARCH = "LEARCH"
    BASELINE = "Behaviour cloning"
    DEMONSTRATOR = "Demonstrator"


@dataclasses.dataclass(frozen=True)
class PolicyKey:
    """Which policy drives: a LEARCH model for ``n`` steps, the baseline or the demonstrator."""

    kind: PolicyKind
    n: int | None = None

    @property
    def label(self) -> str:
        if self.kind is PolicyKind.LEARCH:
            return f"LEARCH N={self.n}"
        return self.kind.value

    @classmethod
    def parse(cls, label: str) -> "PolicyKey":
        match = re.fullmatch(r"LEARCH N=([1-5])", label)
        if match:
            return cls(PolicyKind.LEARCH, int(match.group(1)))
        for kind in (PolicyKind.BASELINE, PolicyKind.DEMONSTRATOR):
            if label == kind.value:
                return cls(kind)
        raise AppError(f"unknown policy {label!r}")


def learch_key(n: int) -> PolicyKey:
    return PolicyKey(PolicyKind.LEARCH, n)


def _locked(method):
    """Run a method under the instance's ``_lock``."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)

    return wrapper


# --------------------------------------------------------------------------------------------
# Shared data


@dataclasses.dataclass(frozen=True)
class DemoEntry:
    """A saved demonstration as listed on the page."""

    name: str
    """File name inside the demonstrations folder."""
    demo: Demonstration

    @property
    def scenario(self) -> str:
        return self.demo.scenario.name

    @property
    def source_kind(self) -> str:
        """``human``, ``expert`` or ``correction`` (the style of an expert is dropped)."""
        return self.demo.source.split(":", 1)[0]


class AppState:
    """The data shared by every tab: saved demonstrations, models (through the trainer)."""

    def __init__(self, data_dir: Path | str, trainer: "Trainer | None" = None):
        self.data_dir = Path(data_dir)
        self.demos_dir = self.data_dir / "demonstrations"
        self.models_dir = self.data_dir / "models"
        self.demos_dir.mkdir(parents=True, exist_ok=True)
        self.models_dir.mkdir(parents=True, exist_ok=True)
        self.trainer = trainer
        self._lock = threading.RLock()
        self._scenarios: dict[str, Scenario] = {}
        self._entries: dict[str, DemoEntry] = {}
        self.ticket = 0
        """The trainer's ticket of the last demonstration saved."""
        self.warnings: list[str] = []
        """Files in the demonstrations folder that could not be loaded (one line each)."""
        self.version = 0
        self._rescan()

    # scenarios

    def scenario_names(self) -> list[str]:
        return bundled_names()

    @_locked
    def scenario(self, name: str) -> Scenario:
        """A bundled scenario, loaded once (demonstrations of it share the same object)."""
        if name not in self._scenarios:
            self._scenarios[name] = load_scenario(name)
        return self._scenarios[name]

    # demonstrations

    @_locked
    def _rescan(self) -> None:
        """Load every demonstration file; files that do not load are listed in ``warnings``."""
        entries: dict[str, DemoEntry] = {}
        warnings = []
        lookup = self._lookup()
        for path in demos_io.demonstration_files(self.demos_dir):
            try:
                entries[path.name] = DemoEntry(path.name, demos_io.load_demonstration(
                    path, scenarios=lookup))
            except UserError as error:
                warnings.append(str(error))
        self._entries = entries
        self.warnings = warnings
        self.version += 1

    def _lookup(self) -> dict[str, Scenario]:
        """Every bundled scenario, loaded once, so that all worlds of one scenario share one
        object (world equality compares scenarios by identity)."""
        for name in bundled_names():
            self.scenario(name)
        return dict(self._scenarios)

    @_locked
    def entries(self, scenario: str | None = None) -> list[DemoEntry]:
        """Saved demonstrations, oldest first (of one scenario if given)."""
        entries = sorted(self._entries.values(), key=lambda e: (e.demo.created, e.name))
        return [e for e in entries if scenario is None or e.scenario == scenario]

    @_locked
    def demonstrations(self, scenario: str) -> list[Demonstration]:
        return [e.demo for e in self.entries(scenario)]

    @_locked
    def counts(self) -> dict[tuple[str, str], int]:
        """Number of saved demonstrations per ``(scenario, source kind)``."""
        counter = collections.Counter((e.scenario, e.source_kind) for e in self._entries.values())
        return dict(sorted(counter.items()))

    @_locked
    def save(self, demo: Demonstration, goal: "Goal | None" = None) -> DemoEntry:
        """Save a demonstration (atomically, by :mod:`learch.demos.files`); it joins training.

        ``goal``: for a correction, what the corrected model should do (see the trainer).
        """
        path = demos_io.save_demonstration(demo, self.demos_dir)
        entry = DemoEntry(Path(path).name, demo)
        self._entries[entry.name] = entry
        self.version += 1
        if self.trainer is not None:
            self.ticket = self.trainer.add(entry.scenario, [(entry.name, demo)], goal=goal)
        return entry

    @_locked
    def delete(self, name: str) -> None:
        """Delete a saved demonstration file (models already trained on it keep what they learnt)."""
        entry = self._entry(name)
        (self.demos_dir / entry.name).unlink(missing_ok=True)
        del self._entries[entry.name]
        self.version += 1
        if self.trainer is not None:
            self.trainer.forget(entry.scenario, entry.name)

    @_locked
    def read(self, name: str) -> bytes:
        """The bytes of a saved demonstration file, for download."""
        path = self.demos_dir / self._entry(name).name
        try:
            return path.read_bytes()
        except OSError as error:
            raise AppError(f"{path}: cannot be read ({error.strerror or error})") from None

    def _entry(self, name: str) -> DemoEntry:
        if name not in self._entries:
            raise AppError(f"no saved demonstration named {name!r}")
        return self._entries[name]

    def upload(self, filename: str, content: bytes) -> DemoEntry:
        """Validate an uploaded file with the demonstration loader, then save it.

        A bad file raises :class:`UploadError` naming the file and the problem; nothing changes.
        """
        safe = Path(filename).name or "upload"
        if len(content) > MAX_UPLOAD_BYTES:
            raise UploadError(f"{safe}: file too large ({len(content)} bytes, at most "
                              f"{MAX_UPLOAD_BYTES})")
        if Path(safe).suffix not in demos_io.SUFFIXES:
            raise UploadError(f"{safe}: not a demonstration file (expected "
                              f"{', '.join(demos_io.SUFFIXES)})")
        with self._lock:
            try:
                demo = demos_io.loads(content, name=safe, scenarios=self._lookup())
            except UserError as error:
                raise UploadError(str(error)) from None
            return self.save(demo)

    # policies

    def policy_keys(self) -> list[PolicyKey]:
        """The policies the page offers: LEARCH for each trained N, the baseline, the expert."""
        steps = self.trainer.steps() if self.trainer is not None else ()
        keys = [learch_key(n) for n in steps]
        return keys + [PolicyKey(PolicyKind.BASELINE), PolicyKey(PolicyKind.DEMONSTRATOR)]

    def policy(self, scenario: str, key: PolicyKey):
        """A policy to drive with (a snapshot: training goes on meanwhile), or ``None`` if
        that model has not been trained yet."""
        if key.kind is PolicyKind.DEMONSTRATOR:
            from learch.expert.demonstrator import Demonstrator

            return Demonstrator()
        if self.trainer is None:
            return None
        if key.kind is PolicyKind.BASELINE:
            return self.trainer.baseline(scenario)
        return self.trainer.snapshot(scenario, key.n)


# --------------------------------------------------------------------------------------------
# Text shown on the page


def markdown_table(header: Sequence[object], rows: Iterable[Sequence[object]]) -> str:
    """A Markdown table with every column left-aligned, its headers included (without
    alignment markers the page centres headers over left-aligned values)."""
    lines = ["| " + " | ".join(str(h) for h in header) + " |", "|" + ":---|" * len(header)]
    lines += ["| " + " | ".join(str(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Live figures of an episode


@dataclasses.dataclass(frozen=True)
class Figures:
    """Per-side figures shown live (DESIGN §5's definitions, from learch.evaluation.episodes)."""

    tick: int
    waypoints: int
    n_waypoints: int
    collisions: int
    direction_changes: int
    stuck: bool
    longest_stall: int
    done: bool
    timed_out: bool

    @property
    def outcome(self) -> str:
        if self.done:
            return "success"
        if self.timed_out:
            return "time up"
        return "running"


def figures(worlds: Sequence[World], commands: Sequence[str],
            stuck_ticks: int = DEFAULT_STUCK_TICKS) -> Figures:
    """Figures of an episode so far, with ``stuck`` as in :func:`learch.evaluation.episodes.rollout_policy`."""
    scenario = worlds[0].scenario
    longest = longest_stall(worlds)
    last = worlds[-1]
    return Figures(
        tick=last.tick,
        waypoints=last.waypoint_index,
        n_waypoints=len(scenario.waypoints),
        collisions=last.collisions,
        direction_changes=count_direction_changes(commands),
        stuck=longest >= stuck_ticks,
        longest_stall=longest,
        done=last.done,
        timed_out=last.timed_out,
    )


def random_start(scenario: Scenario, rng: random.Random) -> Position:
    """One of the scenario's starts; for a single-start scenario, any free cell reachable from
    it where no agent starts and that is not a waypoint."""
    if len(scenario.starts) > 1:
        return rng.choice(scenario.starts)
    blocked = {spec.start for spec in scenario.agents} | set(scenario.waypoints)
    seen = {scenario.starts[0]}
    frontier = [scenario.starts[0]]
    while frontier:
        x, y = frontier.pop()
        for cell in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if cell not in seen and scenario.is_free(cell):
                seen.add(cell)
                frontier.append(cell)
    cells = sorted(seen - blocked) or [scenario.starts[0]]
    return rng.choice(cells)


def choose_start(scenario: Scenario, mode: StartMode, rng: random.Random) -> Position:
    return scenario.starts[0] if mode is StartMode.DEFAULT else random_start(scenario, rng)


def check_command(world: World, command: str) -> None:
    """Raise :class:`RefusedCommand` with the reason if ``command`` is not valid in ``world``."""
    scenario = world.scenario
    if command not in COMMANDS or command not in scenario.commands:
        raise RefusedCommand(f"{command!r} is not a command of scenario {scenario.name!r} "
                             f"(its commands: {', '.join(scenario.commands)})")
    if world.done:
        raise RefusedCommand("the last waypoint is reached: only Stop is left")
    if command not in valid_commands(world):
        x, y = world.robot
        dx, dy = {"up": (0, 1), "left": (-1, 0), "right": (1, 0), "down": (0, -1)}[command]
        target = (x + dx, y + dy)
        where = "off the map" if not scenario.in_bounds(target) else "into an obstacle"
        raise RefusedCommand(f"{command.capitalize()} is refused: it leads {where} "
                             f"(robot at {world.robot})")


# --------------------------------------------------------------------------------------------
# Demonstrate


class DemonstrateEpisode:
    """A person drives the robot tick by tick; the episode is saved as a ``human`` demonstration."""

    def __init__(self, state: AppState, scenario: str, seed: int = 0):
        self._lock = threading.RLock()
        self.state = state
        self.rng = random.Random(seed)
        self.start_mode = StartMode.DEFAULT
        self.scenario = state.scenario(scenario)
        self.seed = seed
        self.restart()

    @_locked
    def restart(self) -> None:
        self.seed = self.rng.randrange(2**31)
        self.start = choose_start(self.scenario, self.start_mode, random.Random(self.seed))
        self.worlds: list[World] = [initial_world(self.scenario, self.start)]
        self.commands: list[str] = []
        self.phase = DemoPhase.RECORDING

    @_locked
    def set_scenario(self, name: str) -> None:
        self.scenario = self.state.scenario(name)
        self.restart()

    @_locked
    def set_start_mode(self, mode: StartMode) -> None:
        self.start_mode = mode
        self.restart()

    @property
    def world(self) -> World:
        return self.worlds[-1]

    @_locked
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

    @_locked
    def undo(self) -> World:
        if not self.commands:
            raise RefusedCommand("nothing to undo: the episode is at tick 0")
        self.commands.pop()
        self.worlds.pop()
        self.phase = DemoPhase.RECORDING
        return self.world

    @_locked
    def finish(self) -> DemoEntry:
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

    @_locked
    def discard(self) -> None:
        self.restart()


# --------------------------------------------------------------------------------------------
# Compare


@dataclasses.dataclass
class Side:
    """One side of the comparison: a policy and the episode it drives."""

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
            self.error = f"{self.key.label} failed at tick {world.tick}: {error}"
            return
        self.worlds.append(after)
        self.commands.append(command)

    def figures(self) -> Figures:
        return figures(self.worlds, self.commands)


class Paced:
    """A replayed episode: play/pause and a speed in ticks per second, paced on the server
    (``advance(now)``), on a scenario and start the user picks. Subclasses hold ``state``,
    ``scenario``, ``start_mode`` and ``_lock``, and define ``reset(new_start=False)``."""

    play: Play
    speed: float
    _last: float

    @_locked
    def set_scenario(self, name: str) -> None:
        self.scenario = self.state.scenario(name)
        self.reset(new_start=True)

    @_locked
    def set_start_mode(self, mode: StartMode) -> None:
        self.start_mode = mode
        self.reset(new_start=True)

    def _pace_init(self) -> None:
        self.play = Play.PAUSED
        self.speed = DEFAULT_SPEED
        self._last = 0.0

    def due(self, now: float) -> bool:
        if self.play is not Play.PLAYING or now - self._last < 1.0 / max(self.speed, 0.1) - 1e-6:
            return False
        self._last = now
        return True


class CompareEpisode(Paced):
    """Two policies drive the same scenario from the same start, side by side."""

    def __init__(self, state: AppState, scenario: str, seed: int = 0,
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

    @_locked
    def reset(self, new_start: bool = False) -> None:
        """Both sides back to tick 0 with the current policies (fresh snapshots)."""
        if new_start:
            self.start = choose_start(self.scenario, self.start_mode, self.rng)
        world = initial_world(self.scenario, self.start)
        self.sides = [
            Side(key, self.state.policy(self.scenario.name, key), [world]) for key in self.keys
        ]
        self.play = Play.PAUSED

    @_locked
    def set_policy(self, index: int, key: PolicyKey) -> None:
        self.keys[index] = key
        self.reset()

    @_locked
    def step(self) -> None:
        for side in self.sides:
            side.step()
        if self.over:
            self.play = Play.PAUSED

    @_locked
    def toggle_play(self) -> None:
        if self.over:
            self.reset()
        self.play = Play.PAUSED if self.play is Play.PLAYING else Play.PLAYING

    @_locked
    def advance(self, now: float) -> bool:
        """Step if playing and a tick is due; ``True`` if anything changed."""
        if not self.due(now):
            return False
        self.step()
        return True

    @property
    def over(self) -> bool:
        return all(side.over for side in self.sides)

    @_locked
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

    @_locked
    def summary(self) -> str:
        """Markdown: the figures of both sides (an end-of-episode summary once both are over)."""
        figs = [s.figures() for s in self.sides]
        table = [
            ("outcome", [f.outcome for f in figs]),
            ("tick", [str(f.tick) for f in figs]),
            ("waypoints reached", [f"{f.waypoints}/{f.n_waypoints}" for f in figs]),
            ("collisions", [str(f.collisions) for f in figs]),
            ("direction changes", [str(f.direction_changes) for f in figs]),
            ("stuck", ["yes" if f.stuck else "no" for f in figs]),
        ]
        rows = markdown_table(["", *(s.key.label for s in self.sides)],
                              [[name, *values] for name, values in table])
        title = "**End of episode**" if self.over else "**Live figures**"
        notes = [s.error or f"{s.key.label}: no model trained yet" for s in self.sides
                 if s.error or s.policy is None]
        if self.over:
            notes = [_verdict(s.key.label, f) for s, f in zip(self.sides, figs)
                     if not (s.error or s.policy is None)] + notes
        return "\n".join([title, "", rows, *(["", *notes] if notes else [])])


def _verdict(label: str, f: Figures) -> str:
    """One line of the end-of-episode summary."""
    if f.done:
        text = f"reached the last waypoint at tick {f.tick}"
    elif f.timed_out:
        text = f"ran out of time at tick {f.tick} after reaching {f.waypoints}/{f.n_waypoints}"
    else:
        text = f"stopped at tick {f.tick} after reaching {f.waypoints}/{f.n_waypoints}"
    extra = [f"{f.collisions} collision(s)", f"{f.direction_changes} direction change(s)"]
    if f.stuck:
        extra.append(f"stuck ({f.longest_stall} ticks without progress)")
    return f"- **{label}** {text}; " + ", ".join(extra) + "."


# --------------------------------------------------------------------------------------------
# Correct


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


class CorrectEpisode(Paced):
    """A LEARCH model drives; the person takes over and hands back; a ``correction`` is saved.

    A correction shorter than the model's N: the trainer needs N demonstrated commands from the
    take-over tick to make even one instance, so at hand-back the model's own next commands are
    appended until the demonstrated stretch has N commands (the page says so). This is what
    would happen anyway after hand-back: the model drives on from where the person left it.

    The trainer weighs a correction as ``TrainSettings.correction_weight`` copies and trains
    the corrected model until it takes the person's command at the take-over tick (or
    ``correction_iter`` iterations pass); :meth:`poll` then shows the old and new command.
    """

    def __init__(self, state: AppState, scenario: str, seed: int = 0,
                 key: PolicyKey = learch_key(5)):
        self._lock = threading.RLock()
        self.state = state
        self.rng = random.Random(seed)
        self.scenario = state.scenario(scenario)
        self.start_mode = StartMode.DEFAULT
        self.start = self.scenario.starts[0]
        self.key = key
        self.message = ""
        self.retrained: Retrained | None = None
        self.ticket: int | None = None
        self._pace_init()
        self.reset()

    @_locked
    def reset(self, new_start: bool = False) -> None:
        if new_start:
            self.start = choose_start(self.scenario, self.start_mode, self.rng)
        self.policy = self.state.policy(self.scenario.name, self.key)
        self.worlds: list[World] = [initial_world(self.scenario, self.start)]
        self.commands: list[str] = []
        self.takeover: int | None = None
        self.before: str | None = None
        self.phase = CorrectPhase.DRIVING
        self.play = Play.PAUSED
        self.retrained = None
        self.ticket = None
        self.message = "" if self.policy is not None else f"{self.key.label}: no model yet"

    @_locked
    def set_model(self, key: PolicyKey) -> None:
        if key.kind is not PolicyKind.LEARCH:
            raise AppError("only a LEARCH model can be corrected")
        self.key = key
        self.reset()

    @property
    def world(self) -> World:
        return self.worlds[-1]

    @_locked
    def step(self) -> None:
        """The model takes one tick (while driving)."""
        if self.phase not in (CorrectPhase.DRIVING, CorrectPhase.RETRAINED):
            raise RefusedCommand("the model is not driving: hand back first")
        if self.policy is None:
            self.policy = self.state.policy(self.scenario.name, self.key)
            if self.policy is None:
                raise RefusedCommand(f"{self.key.label} has no trained model yet")
        if self.world.over:
            self.play = Play.PAUSED
            return
        command = self.policy.act(self.world)
        self.worlds.append(step(self.world, command))
        self.commands.append(command)
        if self.world.over:
            self.play = Play.PAUSED

    @_locked
    def toggle_play(self) -> None:
        if self.phase not in (CorrectPhase.DRIVING, CorrectPhase.RETRAINED):
            raise RefusedCommand("the model is not driving: hand back first")
        self.play = Play.PAUSED if self.play is Play.PLAYING else Play.PLAYING

    @_locked
    def advance(self, now: float) -> bool:
        if self.phase not in (CorrectPhase.DRIVING, CorrectPhase.RETRAINED) or not self.due(now):
            return False
        try:
            self.step()
        except AppError as error:
            self.play = Play.PAUSED
            self.message = str(error)
        return True

    @_locked
    def refresh_missing(self) -> bool:
        """At tick 0 while driving, take the latest snapshot of the model; ``True`` if new."""
        if self.phase is not CorrectPhase.DRIVING or self.commands:
            return False
        policy = self.state.policy(self.scenario.name, self.key)
        if policy is self.policy:
            return False
        self.policy = policy
        self.message = "" if policy is not None else f"{self.key.label}: no model yet"
        return True

    @_locked
    def take_over(self) -> None:
        """Pause the model; from this tick the person drives."""
        if self.phase is not CorrectPhase.DRIVING and self.phase is not CorrectPhase.RETRAINED:
            raise RefusedCommand("already taken over" if self.phase is CorrectPhase.TAKEN_OVER
                                 else "wait for retraining to finish")
        if self.policy is None:
            raise RefusedCommand(f"{self.key.label} has no trained model yet")
        if self.world.over:
            raise RefusedCommand("the episode is over: Reset to start again")
        self.play = Play.PAUSED
        self.phase = CorrectPhase.TAKEN_OVER
        self.takeover = len(self.commands)
        self.before = self.policy.act(self.world)
        self.retrained = None
        self.message = (f"You drive from tick {self.takeover} (the model would go "
                        f"{self.before}). Give commands, then Hand back.")

    @_locked
    def command(self, command: str) -> None:
        if self.phase is not CorrectPhase.TAKEN_OVER:
            raise RefusedCommand("press Take over first")
        check_command(self.world, command)
        self.worlds.append(step(self.world, command))
        self.commands.append(command)

    @_locked
    def undo(self) -> None:
        if self.phase is not CorrectPhase.TAKEN_OVER or len(self.commands) <= self.takeover:
            raise RefusedCommand("nothing of yours to undo")
        self.commands.pop()
        self.worlds.pop()

    @_locked
    def hand_back(self) -> DemoEntry:
        """Save the correction (extended by the model to N commands if shorter) and retrain."""
        if self.phase is not CorrectPhase.TAKEN_OVER:
            raise RefusedCommand("press Take over first")
        taken = len(self.commands) - self.takeover
        if taken == 0:
            raise RefusedCommand("give at least one command before handing back")
        n = self.key.n or 1
        extended = 0
        while len(self.commands) - self.takeover < n and not self.world.over:
            command = self.policy.act(self.world)
            self.worlds.append(step(self.world, command))
            self.commands.append(command)
            extended += 1
        demo = Demonstration(
            scenario=self.scenario,
            start=self.start,
            commands=tuple(self.commands),
            source="correction",
            created=now_iso(),
            instances_from=self.takeover,
        )
        human = self.commands[self.takeover]
        from app.trainer import Goal

        with self.state._lock:
            entry = self.state.save(demo, goal=Goal(n, self.worlds[self.takeover], human))
            self.ticket = self.state.ticket if self.state.trainer is not None else None
        self.retrained = Retrained(tick=self.takeover, human=human, before=self.before)
        self.phase = CorrectPhase.RETRAINING
        note = ""
        if extended:
            note = (f" Your correction had {taken} command(s), shorter than N={n}: the model's "
                    f"own next {extended} command(s) were appended so that it makes a training "
                    f"instance.")
        elif taken < n:
            note = f" The episode ended after {taken} command(s), fewer than N={n}."
        self.message = f"Saved correction {entry.name} from tick {self.takeover}.{note}"
        return entry

    @_locked
    def poll(self) -> bool:
        """While retraining: once the trainer has finished, show the new command. ``True`` if
        the phase changed."""
        if self.phase is not CorrectPhase.RETRAINING:
            return False
        trainer = self.state.trainer
        if trainer is not None and not trainer.done(self.scenario.name, self.key.n, self.ticket):
            return False
        policy = self.state.policy(self.scenario.name, self.key)
        if policy is None:
            return False
        self.policy = policy
        world = self.worlds[self.takeover]
        after = policy.act(world)
        self.retrained = dataclasses.replace(self.retrained, after=after)
        if after != self.retrained.before:
            outcome = "its command changed"
        else:
            outcome = ("its command did not change within the retraining budget; Take over "
                       "again to repeat the correction")
        self.message = (f"At tick {self.takeover} the model chose {self.retrained.before} "
                        f"before retraining and chooses {after} now (you chose "
                        f"{self.retrained.human}): {outcome}. Play to watch it drive on "
                        f"from there.")
        # Back to the take-over tick: the retrained model drives from the same world.
        del self.worlds[self.takeover + 1:]
        del self.commands[self.takeover:]
        self.phase = CorrectPhase.RETRAINED
        return True


# --------------------------------------------------------------------------------------------


class Session:
    """Everything one browser tab has in progress; knows nothing of viser."""

    def __init__(self, state: AppState, scenario: str | None = None, seed: int = 0):
        names = state.scenario_names()
        if scenario is None:
            scenario = DEFAULT_SCENARIO if DEFAULT_SCENARIO in names else names[0]
        self.state = state
        self.demonstrate = DemonstrateEpisode(state, scenario, seed)
        self.compare = CompareEpisode(state, scenario, seed + 1)
        self.correct = CorrectEpisode(state, scenario, seed + 2)

    def key_command(self, command: str) -> str:
        """A keyboard command: it drives the Correct episode while taken over, else Demonstrate.

        Returns the name of the activity it went to.
        """
        if self.correct.phase is CorrectPhase.TAKEN_OVER:
            self.correct.command(command)
            return "Correct"
        self.demonstrate.command(command)
        return "Demonstrate"

    def key_undo(self) -> str:
        """The undo key: like :meth:`key_command`, for Undo."""
        if self.correct.phase is CorrectPhase.TAKEN_OVER:
            self.correct.undo()
            return "Correct"
        self.demonstrate.undo()
        return "Demonstrate"

    def advance(self, now: float | None = None) -> tuple[bool, bool]:
        """Replay ticks that are due; ``(compare changed, correct changed)``."""
        now = time.monotonic() if now is None else now
        compare = self.compare.advance(now)
        correct = self.correct.advance(now)
        correct = self.correct.poll() or correct
        return compare, correct
