"""N chosen online: a policy over several learned horizons (docs/design.md §7, "N chosen online").

:class:`AdaptivePolicy` holds models for a low and a high horizon (e.g. N=1 and N=5) and picks,
tick by tick, what acts, by one documented rule:

* **while the robot makes progress, the high horizon acts**; after ``patience`` consecutive
  ticks without progress the robot is *stalled*, and the ``escape`` rule acts until it
  progresses again.
* *Progress* at a tick is what the evaluation counts (``learch.evaluation.episodes``, "stuck"):
  reaching the next waypoint, or entering a cell not visited since the active waypoint became
  active. Waiting, and pacing over cells already visited, are no progress.

Escapes:

* ``"low"`` (the default): the low horizon acts. Why: a multi-step cost under the safety shield
  avoids every predicted collision but can settle into a plan it re-chooses forever
  (``stop, right, right, right, right``, never executed beyond its first command; or waiting
  for a gap its step-5 prediction never sees open). The one-step model looks no further than
  the next cell, so it takes what is free now, and that often breaks the stall. On generated
  worlds (``learch.repro.families``: random, corridors, traps) the rule with ``patience`` 2, 4
  and 8 reached success 0.81, 0.86 and 0.93 with no collision; 8 is the default.
* ``"progress"``: *commit to a plan that makes progress*. The one-step model fails where its
  cost, not its horizon, is the trouble: with waypoints where no demonstration went it paces
  ``left, right, left, ...`` next to an agent or waits in a corner for ever. The escape looks at
  every candidate sequence of the high model (:meth:`~learch.learn.learner.Learch.plan`) the
  shield allows (the fewest predicted collisions; all of them with ``safety="off"``) and keeps
  those that make progress: first those reaching a cell closer to the active waypoint (geodesic
  distance over static obstacles) than the robot has been since it became active, else those
  entering a cell not visited since. The cheapest of them (ties: the one progressing soonest,
  then the first in lexicographic order) is executed *up to the step that makes its progress*,
  not re-planned after its first command, so "wait one tick, then go" is carried out instead
  of being chosen again at every tick. Each tick of the commitment its remaining steps are
  checked again from the world as it is (:func:`learch.core.world.rollout`); when the robot is
  not where the plan said, or (under the shield) the rest now brings more collisions than
  predicted, the commitment is dropped and the rule decides afresh. When no allowed sequence
  makes progress, the low horizon acts (as ``"low"``). The learned cost still ranks the plans;
  the escape only removes those that keep the robot where it has been, as the shield removes
  those that collide. On training worlds only (seeds 0 and 1 of each family of
  :mod:`learch.repro.families`, 8 demonstrations each; 160 episodes: four validation waypoint
  variants, seeds 4-7, and four validation starts per world, as in
  :func:`learch.repro.beyond.validation_tables`) ``patience`` 1, 2, 3 and 8 reached success
  0.99, 1.00, 1.00 and 1.00, stuck 0.01, 0.00, 0.00 and 0.12 (an escape that comes late leaves
  a stall of 10 ticks behind), direction changes 8.1, 8.0, 8.7 and 8.1 (the demonstrator:
  5.7), no collision; ``"low"`` with patience 8: success 0.92, stuck 0.09.
  :data:`PROGRESS_PATIENCE` (2) is the patience to use with it. Its limit: progress is judged
  by the static geodesic distance and five steps ahead, so a way that is only open as a long
  detour (``complex``'s north door, paced by ``door-guard`` over all three of its cells, where
  the demonstrator goes round by the corridor) is found only when the learned cost itself leads
  there (with ``goal-route``, ``turn`` and the shared cost it does; with the paper's features
  the robot wanders, never stuck, and never through).

Both models act with ``safety`` (default ``"shield"``; ``None``: each model's own). The policy
is deterministic: its choice depends only on the worlds it was shown. It keeps the history of
one episode: a world at tick 0, or one whose tick is not the previous tick + 1 (or of another
scenario), starts a new episode. :attr:`AdaptivePolicy.last_n` is the horizon of the last
command (for the app's display).
"""

from __future__ import annotations

import copy
from typing import Mapping, Sequence

import numpy as np

from learch.core.grid import UNREACHABLE, geodesic_distances
from learch.core.world import DELTAS, Position, World, rollout

DEFAULT_PATIENCE = 8
"""Ticks without progress before the robot counts as stalled (see the module docstring)."""
PROGRESS_PATIENCE = 2
"""The patience chosen on validation data for the ``progress`` escape (module docstring)."""
ESCAPES = ("low", "progress")
"""What acts once the robot is stalled (module docstring)."""


class AdaptivePolicy:
    """Acts with ``models[high]`` while the robot progresses and by the ``escape`` rule after
    ``patience`` ticks without progress (module docstring); ``act(world) -> str``."""

    name = "adaptive"

    def __init__(self, models: Mapping[int, object], low: int = 1, high: int = 5,
                 patience: int = DEFAULT_PATIENCE, safety: str | None = "shield",
                 escape: str = "low"):
        for n in (low, high):
            if n not in models:
                raise ValueError(f"no model for N={n} (models for N={sorted(models)})")
        if isinstance(patience, bool) or not isinstance(patience, int) or patience < 1:
            raise ValueError(f"patience must be an integer of at least 1, got {patience!r}")
        if safety not in ("shield", "off", None):
            raise ValueError(f"unknown safety {safety!r} (choose from shield, off, or None)")
        if escape not in ESCAPES:
            raise ValueError(f"unknown escape {escape!r} (choose from {', '.join(ESCAPES)})")
        if escape == "progress" and not hasattr(models[high], "plan"):
            raise ValueError(f"escape 'progress' needs the N={high} model's plan(world, safety)")
        self.models = dict(models)
        self.low = low
        self.high = high
        self.patience = patience
        self.safety = safety
        self.escape = escape
        self.last_n: int | None = None
        """The horizon whose model chose the last command (``None`` before any)."""
        self.committed: tuple[str, ...] = ()
        """The commands still to execute of the plan the ``progress`` escape committed to."""
        self._distances: dict[tuple[int, int], np.ndarray] = {}
        self._reset(None)

    # ---------------------------------------------------------------------------------------
    # The episode's history

    def _reset(self, world: World | None) -> None:
        self._previous = world
        self._visited = set() if world is None else {world.robot}
        self._best = self._distance(world, world.robot) if world is not None else UNREACHABLE
        self._expected: tuple[Position, int] | None = None
        self._budget = 0
        """The collision count the committed plan was predicted to end with."""
        self.committed = ()
        self.stall = 0
        """Consecutive ticks without progress, up to the current world."""

    def _distance(self, world: World, cell: Position) -> int:
        """Geodesic steps from ``cell`` to ``world``'s active waypoint (0 once done)."""
        if world.done:
            return 0
        if not world.scenario.in_bounds(cell):
            return UNREACHABLE
        key = (id(world.scenario), world.waypoint_index)
        if key not in self._distances:
            if len(self._distances) > 64:
                self._distances.clear()
            self._distances[key] = geodesic_distances(world.scenario, world.active_waypoint,
                                                      world.scenario.commands)
        return int(self._distances[key][cell[1], cell[0]])

    def _observe(self, world: World) -> None:
        """Update the episode's history with ``world`` (a new episode when it does not follow)."""
        previous = self._previous
        if (previous is None or world.tick == 0 or world.tick != previous.tick + 1
                or world.scenario is not previous.scenario):
            self._reset(world)
            return
        if world.waypoint_index > previous.waypoint_index:
            self._visited = {world.robot}
            self._best = self._distance(world, world.robot)
            self.stall = 0
        elif world.robot not in self._visited:
            self._visited.add(world.robot)
            self._best = min(self._best, self._distance(world, world.robot))
            self.stall = 0
        else:
            self.stall += 1
        self._previous = world

    def observe(self, world: World) -> int:
        """Record ``world`` in the episode's history as :meth:`act` does, and return the ticks
        without progress up to it (for a caller that only counts progress: a policy with no
        models to act, ``AdaptivePolicy({1: None})``, is the one progress counter)."""
        self._observe(world)
        return self.stall

    # ---------------------------------------------------------------------------------------
    # Acting

    @property
    def stalled(self) -> bool:
        """No progress for ``patience`` ticks, up to the current world."""
        return self.stall >= self.patience

    def horizon(self) -> int:
        """The N the rule picks for the current world (after :meth:`act` has seen it)."""
        if self.escape == "progress" and (self.committed or self.stalled):
            return self.high if self.committed else self.low
        return self.low if self.stalled else self.high

    def act(self, world: World) -> str:
        """The command for ``world``: the chosen horizon's model's (shielded) command, or the
        next command of the plan the ``progress`` escape committed to."""
        self._observe(world)
        if self.escape == "progress":
            self._keep_commitment(world)
            if not self.committed and self.stalled:
                self.committed = self._progress_plan(world)
                self._budget = rollout(world, self.committed)[-1].collisions
            if self.committed:
                command, self.committed = self.committed[0], self.committed[1:]
                self._expected = (_moved(world.robot, command), world.tick + 1)
                self.last_n = self.high
                return command
        n = self.horizon()
        self.last_n = n
        model = self.models[n]
        if self.safety is None:
            return model.act(world)
        return model.act(world, safety=self.safety)

    def preview(self, world: World) -> tuple[int, tuple[str, ...]]:
        """What :meth:`act` would do at ``world``, recording nothing: the N of the model that
        would choose, and the commands of a commitment it would carry out from ``world``
        (``()`` when the model re-plans at every tick)."""
        probe = copy.copy(self)
        probe._visited = set(self._visited)
        command = probe.act(world)
        expected = probe._expected
        if expected is not None and expected[1] == world.tick + 1 and probe.last_n == self.high \
                and expected is not self._expected:
            return self.high, (command, *probe.committed)
        return probe.last_n, ()

    def _keep_commitment(self, world: World) -> None:
        """Drop the commitment when ``world`` is not the one its plan predicted, or (under the
        shield) when the rest of the plan now brings more collisions than predicted."""
        if not self.committed:
            return
        if self._expected != (world.robot, world.tick):
            self.committed = ()
            return
        if self._safety() == "shield":
            if rollout(world, self.committed)[-1].collisions > self._budget:
                self.committed = ()

    def _safety(self) -> str:
        if self.safety is not None:
            return self.safety
        return getattr(self.models[self.high], "safety", "off")

    def _progress_plan(self, world: World) -> tuple[str, ...]:
        """The commands of the cheapest allowed sequence up to its progress (module
        docstring), or ``()`` when no allowed sequence of the high model makes progress."""
        plan = self.models[self.high].plan(world, safety=self._safety())
        allowed = range(len(plan.candidates))
        if plan.safety == "shield" and plan.collisions:
            fewest = min(plan.collisions)
            allowed = [i for i in allowed if plan.collisions[i] == fewest]
        closer: list[tuple[float, int, int]] = []
        fresh: list[tuple[float, int, int]] = []
        for i in allowed:
            commands, cost = plan.candidates[i]
            at_closer, at_fresh = self._progress_steps(world, commands)
            if at_closer is not None:
                closer.append((cost, at_closer, i))
            elif at_fresh is not None:
                fresh.append((cost, at_fresh, i))
        for tier in (closer, fresh):
            if tier:
                _, at, i = min(tier)
                return tuple(plan.candidates[i][0][:at + 1])
        return ()

    def _progress_steps(self, world: World, commands: Sequence[str]
                        ) -> tuple[int | None, int | None]:
        """The first step of ``commands`` that comes closer than the robot's best, and the first
        that enters a cell not visited (``None`` when none does)."""
        cell, closer, fresh = world.robot, None, None
        for k, command in enumerate(commands):
            cell = _moved(cell, command)
            if fresh is None and cell not in self._visited:
                fresh = k
            if self._distance(world, cell) < self._best:
                closer = k
                break
        return closer, fresh


def _moved(cell: Position, command: str) -> Position:
    dx, dy = DELTAS[command]
    return cell[0] + dx, cell[1] + dy


__all__ = ["DEFAULT_PATIENCE", "ESCAPES", "PROGRESS_PATIENCE", "AdaptivePolicy"]
