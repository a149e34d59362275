"""What the episodes share: start cells, command checks, replay pacing, the timeline (a cursor
over the ticks played so far), live figures, and the plans of LEARCH policies."""

from __future__ import annotations

import collections
import dataclasses
import enum
import logging
import random
import threading
from typing import TYPE_CHECKING, Sequence

from learch_app.errors import RefusedCommand
from learch_app.locking import locked
from learch.core.scenario import Scenario
from learch.core.world import COMMANDS, Position, World, valid_commands
from learch.evaluation.episodes import DEFAULT_STUCK_TICKS, episode_of

if TYPE_CHECKING:  # pragma: no cover
    from learch_app.store import AppState
    from learch.render.overlays import PlanOverlay

logger = logging.getLogger(__name__)

DEFAULT_SPEED = 8.0
"""Replay speed in ticks per second."""
RATE_TICKS = 12
"""The rate reached is measured over this many ticks."""


class StartMode(enum.Enum):
    DEFAULT = "default"
    RANDOM = "random"


class Play(enum.Enum):
    PAUSED = "paused"
    PLAYING = "playing"


class Outcome(enum.Enum):
    SUCCESS = "success"
    TIME_UP = "time up"
    RUNNING = "running"


@dataclasses.dataclass(frozen=True)
class Figures:
    """Per-side figures shown live (docs/design.md §5's definitions, from learch.evaluation.episodes)."""

    tick: int
    waypoints: int
    n_waypoints: int
    collisions: int
    avoidable_collisions: int
    """Collisions some valid command at the tick before would have escaped
    (:func:`learch.evaluation.episodes.avoidable_collisions`)."""
    direction_changes: int
    stuck: bool
    longest_stall: int
    done: bool
    timed_out: bool

    @property
    def outcome(self) -> Outcome:
        if self.done:
            return Outcome.SUCCESS
        if self.timed_out:
            return Outcome.TIME_UP
        return Outcome.RUNNING


def figures(worlds: Sequence[World], stuck_ticks: int = DEFAULT_STUCK_TICKS) -> Figures:
    """Figures of an episode so far (consecutive ``worlds`` from its start): those of its
    :func:`learch.evaluation.episodes.episode_of`, the evaluation's own."""
    episode = episode_of(worlds, stuck_ticks)
    last = worlds[-1]
    return Figures(
        tick=episode.ticks,
        waypoints=episode.waypoints_reached,
        n_waypoints=len(last.scenario.waypoints),
        collisions=episode.collisions,
        avoidable_collisions=episode.avoidable_collisions,
        direction_changes=episode.direction_changes,
        stuck=episode.stuck,
        longest_stall=episode.longest_stall,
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


def check_listed_start(scenario: Scenario, index: int) -> None:
    """Raise :class:`RefusedCommand` unless ``scenario`` lists a start ``index``."""
    if not 0 <= index < len(scenario.starts):
        raise RefusedCommand(f"{scenario.name} lists {len(scenario.starts)} starts, not a "
                             f"start {index + 1}")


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


class Paced:
    """A replayed episode: play/pause and a speed in ticks per second, paced on the server
    (``advance(now)``), on a scenario and start the user picks. Subclasses call
    :meth:`_episode_init` first and define ``reset(new_start=False)``."""

    play: Play
    speed: float
    _last: float

    listed_start: int | None = None
    """The index in ``scenario.starts`` chosen in Start, if one of its listed starts was
    (``None``: ``start_mode`` decides)."""

    @locked
    def set_scenario(self, name: str) -> None:
        self.scenario = self.state.scenario(name)
        self.listed_start = None
        self.reset(new_start=True)

    @locked
    def set_start_mode(self, mode: StartMode) -> None:
        self.start_mode, self.listed_start = mode, None
        self.reset(new_start=True)

    @locked
    def set_listed_start(self, index: int) -> None:
        """Start at the scenario's listed start ``index`` (0 is the default start)."""
        check_listed_start(self.scenario, index)
        self.set_start_mode(StartMode.DEFAULT)  # a subclass's refusal comes first
        self.listed_start = index
        self.reset(new_start=True)

    def _new_start(self) -> Position:
        """The start of a new episode: the listed start chosen, or one by ``start_mode``."""
        listed = self.listed_start
        if listed is not None and listed < len(self.scenario.starts):
            return self.scenario.starts[listed]
        self.listed_start = None
        return choose_start(self.scenario, self.start_mode, self.rng)

    @locked
    def set_speed(self, speed: float) -> None:
        self.speed = float(speed)

    def _episode_init(self, state: "AppState", scenario: str, seed: int) -> None:
        """What every episode starts with: its lock, the shared state, a seeded random
        source, the scenario at its first start, paused at the default speed."""
        self._lock = threading.RLock()
        self.state = state
        self.rng = random.Random(seed)
        self.scenario = state.scenario(scenario)
        self.start_mode = StartMode.DEFAULT
        self.start = self.scenario.starts[0]
        self.play = Play.PAUSED
        self.speed = DEFAULT_SPEED
        self._last = 0.0

    def due(self, now: float) -> bool:
        """Whether a tick is due at ``now`` (playing, and ``1 / speed`` seconds after the last
        one was due). The schedule is kept, not restarted at ``now``: a ticker passing every
        40 ms used to round 50 ms up to 80 (speed 20 played 12.5 ticks/s); after a stall of
        more than two ticks it restarts at ``now`` rather than rushing to catch up."""
        interval = 1.0 / max(self.speed, 0.1)
        if self.play is not Play.PLAYING or now - self._last < interval - 1e-6:
            return False
        self._last = self._last + interval if now - self._last < 2 * interval else now
        played = getattr(self, "_played", None)
        if played is None:
            played = self._played = collections.deque(maxlen=RATE_TICKS)
        if played and now - played[-1] > 2 * interval + 0.5:  # played again after a pause
            played.clear()
        played.append(now)
        return True

    def reached(self, now: float) -> float | None:
        """Ticks per second played over the last :data:`RATE_TICKS` ticks (``None`` when not
        playing or too few ticks yet): what the page shows next to the speed asked."""
        played = getattr(self, "_played", None)
        if self.play is not Play.PLAYING or not played or len(played) < 3 or \
                now - played[-1] > 2.0 / max(self.speed, 0.1) + 0.5:
            return None
        return (len(played) - 1) / max(played[-1] - played[0], 1e-6)


class Timeline:
    """A cursor over the ticks played so far (docs/design.md §6: step back, scrub). ``cursor`` is the
    index of the world shown, or ``None`` to follow the latest one. Subclasses hold ``play``
    and ``_lock`` and define ``_last_index()``; stepping forward over recorded ticks goes
    through :meth:`_forward_recorded` before anything new is played."""

    cursor: int | None = None
    play: Play

    def _last_index(self) -> int:
        raise NotImplementedError

    def shown_index(self) -> int:
        last = self._last_index()
        return last if self.cursor is None else min(self.cursor, last)

    def _check_scrub(self) -> None:
        """Raise :class:`RefusedCommand` when the timeline may not move now."""

    @locked
    def back(self) -> None:
        """One tick back (the world shown is the one of the tick before)."""
        self._check_scrub()
        index = self.shown_index()
        if index == 0:
            raise RefusedCommand("already at tick 0: nothing to step back to")
        self.play = Play.PAUSED
        self.cursor = index - 1

    @locked
    def seek(self, index: int) -> None:
        """Show the world of tick ``index`` (clamped to the ticks played)."""
        self._check_scrub()
        last = self._last_index()
        index = max(0, min(int(index), last))
        self.play = Play.PAUSED
        self.cursor = None if index >= last else index

    def _forward_recorded(self) -> bool:
        """One recorded tick forward; ``False`` when the cursor already follows the latest."""
        if self.cursor is None:
            return False
        self.cursor += 1
        if self.cursor >= self._last_index():
            self.cursor = None
        return True


def plan_of(policy, world: World) -> "PlanOverlay | None":
    """The N-step plan a learned policy chooses at ``world`` (a
    :class:`learch.policies.Planner`: its ``plan`` under its safety), ready to draw; ``None``
    for other policies, at the end of an episode, or if planning failed."""
    from learch.policies import Planner
    from learch.render.overlays import plan_overlay

    if not isinstance(policy, Planner) or world.over:
        return None
    try:
        plan = policy.plan(world)
    except Exception:  # a plan that cannot be drawn must not stop the replay
        logger.exception("no plan at tick %d", world.tick)
        return None
    return plan_overlay(world, plan.commands, plan.first_command_costs)
