"""Evaluation of a policy by rollouts (docs/design.md §5; paper section 3.5, Figs. 8, 10, 11).

A *policy* is anything with ``act(world) -> str``: a :class:`learch.learn.learner.Learch` model, the
behaviour-cloning baseline, the scripted demonstrator. Everything here is deterministic: the
world is, and so are the policies we evaluate, so an episode is fixed by its scenario, start
and policy.

Per episode (:class:`Episode`):

* ``success``: the last waypoint was reached within ``max_ticks`` (default: the scenario's
  horizon); ``ticks``: ticks taken (the tick of success, or ``max_ticks``).
* ``collisions``: as counted by :func:`learch.core.world.step` (entering an agent's cell or swapping
  cells with it).
* ``avoidable_collisions`` (docs/design.md §7): collisions the robot could have avoided at the tick
  they happened, by the world model. At each tick the command taken brings ``k`` new
  collisions (``World.collisions`` after :func:`learch.core.world.step` minus before); every
  valid command of that world brings some number, the fewest being ``m``. The tick counts
  ``k - m`` avoidable collisions: the *excess* over the best the robot could do there.
  When at most one collision is possible in a tick this is exactly the reading of
  docs/design.md §7 (a collision is avoidable when some valid command led to a world without
  it). The excess is
  chosen over "count ``k`` when ``m == 0``, else nothing" because a tick with two collisions
  where one was forced would then count none, hiding a real mistake; the excess is never
  more than ``collisions``, adds up over ticks, and is 0 for a policy that takes a
  fewest-collision command at every tick. It looks one tick back only: a collision that the
  robot made inevitable earlier (walking into a dead end an agent then closes) is not
  avoidable, since at the tick before it no command escaped it.
* ``stuck`` (the "freezing robot" of paper Fig. 10): at some point the robot made no progress
  for ``stuck_ticks`` consecutive ticks (:func:`longest_stall`). *Progress* at a tick is
  reaching a new waypoint, or entering a cell not yet visited since the active waypoint became
  active. That covers every tick that brings the robot closer to the waypoint than ever before
  (such a cell cannot have been visited), and also a detour through fresh cells: the smooth
  demonstrator's tour of ``complex`` has stretches of 14 ticks that bring it no closer (by
  geodesic distance) yet are plainly not frozen. Waiting, and pacing or oscillating over cells
  already visited, are no progress.
* ``direction_changes`` (smoothness, paper Fig. 8): the number of times a move differs from the
  previous *move*. Stops are skipped: they neither count as a change nor reset the direction,
  so ``up, stop, up`` has 0 changes and ``up, stop, right`` has 1; a reversal (``up, down``)
  is one change. ``stops`` counts the stop commands separately (before success).
* ``waypoints_reached``: how many of the scenario's ordered waypoints were reached.

:func:`evaluate` runs episodes over starts and aggregates them into a :class:`Summary` of
per-episode means and rates. :func:`first_command_agreement` measures how often a policy's
command equals a demonstration's on the demonstration's own worlds (docs/design.md §5; the paper's
"mismatches", e.g. 1 of 142).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Iterable, Protocol, Sequence, runtime_checkable

import numpy as np

from learch.core.scenario import Scenario
from learch.core.world import (Position, World, avoidable_at, initial_world, rollout, step,
                               valid_commands)

DEFAULT_STUCK_TICKS = 10
"""Ticks without progress after which an episode counts as stuck."""


@runtime_checkable
class Policy(Protocol):
    """What drives: ``act(world) -> str`` (:mod:`learch.policies` names and builds them)."""

    def act(self, world: World) -> str: ...


class PolicyError(RuntimeError):
    """A policy returned a command it may not take: a bug in the policy, not a user mistake."""


@dataclasses.dataclass(frozen=True, eq=False)
class Episode:
    """One rollout of a policy from one start; :meth:`worlds` replays it exactly."""

    scenario: Scenario = dataclasses.field(repr=False)
    start: Position
    commands: tuple[str, ...]
    """The policy's commands, one per tick, from tick 0."""
    success: bool
    ticks: int
    collisions: int
    avoidable_collisions: int
    """Collisions beyond the fewest any valid command allowed at their tick (module docstring)."""
    stuck: bool
    longest_stall: int
    """The longest run of consecutive ticks without progress."""
    direction_changes: int
    stops: int
    waypoints_reached: int

    def worlds(self) -> list[World]:
        """Every world of the episode, ``len(commands) + 1`` of them."""
        return rollout(initial_world(self.scenario, self.start), self.commands)

    def to_dict(self) -> dict:
        """Every field, JSON-ready (the scenario by name)."""
        out = {field.name: getattr(self, field.name) for field in dataclasses.fields(self)}
        out.update(scenario=self.scenario.name, start=list(self.start),
                   commands=list(self.commands))
        return out


class Metric:
    """One figure of :class:`Summary`, declared in its body: the per-episode mean (or rate) of
    an :class:`Episode` field. As a class attribute it reads that mean off a summary."""

    def __init__(self, field: str, title: str, reported: bool = True):
        self.field = field
        """The :class:`Episode` field it is the mean of."""
        self.title = title
        """The column title of printed tables."""
        self.reported = reported
        """In the experiments' tables (``reproduce``'s "Beyond the paper", ``sweep``)."""
        self.name = ""
        """The :class:`Summary` attribute, and the column of every table and CSV."""
        self.__doc__ = f"Per-episode mean of ``Episode.{field}``."

    def __set_name__(self, owner, name: str) -> None:
        self.name = name

    def __get__(self, summary, owner=None):
        return self if summary is None else summary._mean(self.field)

    def __repr__(self) -> str:
        return f"Metric({self.name!r}, field={self.field!r})"


@dataclasses.dataclass(frozen=True, eq=False)
class Summary:
    """Episodes of one policy on one scenario, with per-episode means and rates."""

    scenario: Scenario = dataclasses.field(repr=False)
    episodes: tuple[Episode, ...]

    # The figures, in column order: declaring one here is all it takes (METRICS below; to_dict,
    # ``eval``'s table, the experiments' CSVs and tables and the page follow).
    success_rate = Metric("success", "success")
    collisions = Metric("collisions", "collisions")
    avoidable_collisions = Metric("avoidable_collisions", "avoidable")
    """Mean avoidable collisions per episode (module docstring)."""
    stuck_rate = Metric("stuck", "stuck")
    direction_changes = Metric("direction_changes", "turns")
    ticks = Metric("ticks", "ticks")
    waypoints = Metric("waypoints_reached", "waypoints", reported=False)
    """Mean number of waypoints reached."""
    stops = Metric("stops", "stops", reported=False)

    def _mean(self, field: str) -> float:
        if not self.episodes:
            return math.nan
        return float(np.mean([float(getattr(e, field)) for e in self.episodes]))

    @property
    def n_episodes(self) -> int:
        return len(self.episodes)

    def __repr__(self) -> str:
        """The aggregate figures on one line (the episodes are in ``.episodes``)."""
        return (
            f"Summary({self.scenario.name}: {self.n_episodes} episodes, "
            f"success {self.success_rate:.2f}, collisions {self.collisions:.2f} "
            f"({self.avoidable_collisions:.2f} avoidable), "
            f"direction changes {self.direction_changes:.1f}, stuck {self.stuck_rate:.2f}, "
            f"ticks {self.ticks:.1f}, waypoints {self.waypoints:.1f})"
        )

    def to_dict(self) -> dict:
        """The aggregate figures (:data:`METRICS`), JSON-ready (the episodes are left out)."""
        return {"scenario": self.scenario.name, "episodes": self.n_episodes,
                **{metric.name: getattr(self, metric.name) for metric in METRICS}}


METRICS: tuple[Metric, ...] = tuple(value for value in vars(Summary).values()
                                    if isinstance(value, Metric))
"""The evaluation's figures, in column order: those declared in :class:`Summary`."""
REPORTED: tuple[Metric, ...] = tuple(metric for metric in METRICS if metric.reported)
"""The figures of the experiments' tables."""


@dataclasses.dataclass(frozen=True)
class Agreement:
    """First-command agreement of a policy with demonstrations on their own worlds."""

    agreed: int
    total: int

    @property
    def mismatches(self) -> int:
        return self.total - self.agreed

    @property
    def rate(self) -> float:
        return self.agreed / self.total if self.total else math.nan


# --------------------------------------------------------------------------------------------


def count_direction_changes(commands: Iterable[str]) -> int:
    """Changes between consecutive moves, stops skipped (see the module docstring)."""
    changes = 0
    previous = None
    for command in commands:
        if command == "stop":
            continue
        if previous is not None and command != previous:
            changes += 1
        previous = command
    return changes


def longest_stall(worlds: Sequence[World]) -> int:
    """The longest run of consecutive ticks without progress in the episode ``worlds``.

    Progress (module docstring): a new waypoint, or a cell not visited since the active
    waypoint became active.
    """
    if not worlds:
        return 0
    visited = {worlds[0].robot}
    stall = longest = 0
    for before, after in zip(worlds, worlds[1:]):
        if after.waypoint_index > before.waypoint_index:
            visited = {after.robot}
            stall = 0
        elif after.robot not in visited:
            visited.add(after.robot)
            stall = 0
        else:
            stall += 1
            longest = max(longest, stall)
    return longest


def stall_ticks(worlds: Sequence[World]) -> int:
    """All the ticks without progress (:func:`longest_stall`'s notion) before the last waypoint
    is reached, in the episode ``worlds``: the waiting and pacing of an episode, added up
    wherever they happen (ticks after the end, where only ``stop`` is left, are not counted)."""
    if not worlds:
        return 0
    visited = {worlds[0].robot}
    count = 0
    for before, after in zip(worlds, worlds[1:]):
        if before.done:
            break
        if after.waypoint_index > before.waypoint_index:
            visited = {after.robot}
        elif after.robot not in visited:
            visited.add(after.robot)
        else:
            count += 1
    return count


def avoidable_collisions(worlds: Sequence[World]) -> int:
    """Avoidable collisions over consecutive ``worlds`` of one episode (module docstring)."""
    return sum(avoidable_at(before, after) for before, after in zip(worlds, worlds[1:]))


def policy_name(policy: object) -> str:
    return getattr(policy, "name", None) or type(policy).__name__


def rollout_policy(policy: Policy, scenario: Scenario, start: Position | None = None,
                   max_ticks: int | None = None,
                   stuck_ticks: int = DEFAULT_STUCK_TICKS) -> Episode:
    """Let ``policy`` drive from ``start`` until success or ``max_ticks`` (default: horizon).

    Raises :class:`PolicyError` when the policy returns a command that is not valid.
    """
    if stuck_ticks < 1:
        raise ValueError(f"stuck_ticks must be at least 1, got {stuck_ticks}")
    limit = scenario.horizon if max_ticks is None else int(max_ticks)
    world = initial_world(scenario, start)
    worlds = [world]
    while not world.done and world.tick < limit:
        command = policy.act(world)
        valid = valid_commands(world)
        if command not in valid:
            raise PolicyError(
                f"policy {policy_name(policy)} returned {command!r} at tick {world.tick} "
                f"(robot at {world.robot}; valid: {', '.join(valid)})"
            )
        world = step(world, command)
        worlds.append(world)
    return episode_of(worlds, stuck_ticks)


def episode_of(worlds: Sequence[World], stuck_ticks: int = DEFAULT_STUCK_TICKS) -> Episode:
    """The :class:`Episode` of consecutive ``worlds`` from a start (an episode so far, too)."""
    commands = [w.last_command for w in worlds[1:]]
    longest = longest_stall(worlds)
    world = worlds[-1]
    return Episode(
        scenario=world.scenario,
        start=worlds[0].robot,
        commands=tuple(commands),
        success=world.done,
        ticks=world.tick,
        collisions=world.collisions,
        avoidable_collisions=avoidable_collisions(worlds),
        stuck=longest >= stuck_ticks,
        longest_stall=longest,
        direction_changes=count_direction_changes(commands),
        stops=commands.count("stop"),
        waypoints_reached=world.waypoint_index,
    )


def episode_starts(scenario: Scenario, starts: Sequence[Position] | None = None,
                   episodes: int | None = None, seed: int = 0) -> list[Position]:
    """The start of each episode: ``starts`` (default: the scenario's) cycled from ``seed``.

    ``episodes`` defaults to one per start. Episode ``i`` starts at
    ``starts[(seed + i) % len(starts)]``: the seed only rotates the cycle, since worlds and the
    policies evaluated here are deterministic.
    """
    pool = [tuple(s) for s in (scenario.starts if starts is None else starts)]
    if not pool:
        raise ValueError("no starts to evaluate from")
    count = len(pool) if episodes is None else int(episodes)
    if count < 1:
        raise ValueError(f"episodes must be at least 1, got {count}")
    return [pool[(seed + i) % len(pool)] for i in range(count)]


def evaluate(policy: Policy, scenario: Scenario, starts: Sequence[Position] | None = None,
             episodes: int | None = None, seed: int = 0, max_ticks: int | None = None,
             stuck_ticks: int = DEFAULT_STUCK_TICKS) -> Summary:
    """Roll ``policy`` out from each start of :func:`episode_starts` and aggregate."""
    runs = tuple(
        rollout_policy(policy, scenario, start, max_ticks=max_ticks, stuck_ticks=stuck_ticks)
        for start in episode_starts(scenario, starts, episodes, seed)
    )
    return Summary(scenario=scenario, episodes=runs)


def first_command_agreement(policy: Policy, demonstrations: Iterable) -> Agreement:
    """How often ``policy.act`` equals the demonstrated command on the demonstrated worlds.

    Only the demonstrated stretch counts (``instances_from`` onwards, see
    :class:`learch.demos.files.Demonstration`); worlds after the last waypoint are skipped.
    """
    agreed = total = 0
    for demo in demonstrations:
        worlds = demo.worlds()
        for t in range(demo.instances_from, len(demo.commands)):
            if worlds[t].done:
                break
            total += 1
            agreed += policy.act(worlds[t]) == demo.commands[t]
    return Agreement(agreed=agreed, total=total)


__all__ = [
    "Agreement", "DEFAULT_STUCK_TICKS", "METRICS", "REPORTED", "Episode", "Metric", "PolicyError",
    "Summary", "avoidable_at", "episode_of",
    "avoidable_collisions", "count_direction_changes", "episode_starts", "evaluate",
    "first_command_agreement", "longest_stall", "policy_name", "rollout_policy", "stall_ticks",
]
