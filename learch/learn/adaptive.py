"""N chosen online: a policy over several learned horizons (DESIGN §7, "N chosen online").

:class:`AdaptivePolicy` holds models for a low and a high horizon (e.g. N=1 and N=5) and picks,
tick by tick, which one acts, by one documented rule:

* **while the robot makes progress, the high horizon acts**; after ``patience`` consecutive
  ticks without progress, the low horizon acts, until the robot progresses again.
* *Progress* at a tick is what the evaluation counts (``learch.evaluation.episodes``, "stuck"):
  reaching the next waypoint, or entering a cell not visited since the active waypoint became
  active. Waiting, and pacing over cells already visited, are no progress.

Why: a multi-step cost under the safety shield avoids every predicted collision but can settle
into a plan it re-chooses forever (``stop, right, right, right, right``, never executed beyond
its first command; or waiting for a gap its step-5 prediction never sees open). The one-step
model looks no further than the next cell, so it takes what is free now, and that breaks the
stall. On generated worlds (``learch.repro.families``: random, corridors, traps) the rule with
``patience`` 2, 4 and 8 reached success 0.81, 0.86 and 0.93 with no collision; 8 is the default.

Both models act with ``safety`` (default ``"shield"``; ``None``: each model's own). The policy
is deterministic: its choice depends only on the worlds it was shown. It keeps the history of
one episode: a world at tick 0, or one whose tick is not the previous tick + 1 (or of another
scenario), starts a new episode. :attr:`AdaptivePolicy.last_n` is the horizon of the last
command (for the app's display).
"""

from __future__ import annotations

from typing import Mapping

from learch.core.world import World

DEFAULT_PATIENCE = 8
"""Ticks without progress before the low horizon takes over (see the module docstring)."""


class AdaptivePolicy:
    """Acts with ``models[high]`` while the robot progresses, with ``models[low]`` after
    ``patience`` ticks without progress (module docstring); ``act(world) -> str``."""

    name = "adaptive"

    def __init__(self, models: Mapping[int, object], low: int = 1, high: int = 5,
                 patience: int = DEFAULT_PATIENCE, safety: str | None = "shield"):
        for n in (low, high):
            if n not in models:
                raise ValueError(f"no model for N={n} (models for N={sorted(models)})")
        if isinstance(patience, bool) or not isinstance(patience, int) or patience < 1:
            raise ValueError(f"patience must be an integer of at least 1, got {patience!r}")
        if safety not in ("shield", "off", None):
            raise ValueError(f"unknown safety {safety!r} (choose from shield, off, or None)")
        self.models = dict(models)
        self.low = low
        self.high = high
        self.patience = patience
        self.safety = safety
        self.last_n: int | None = None
        """The horizon whose model chose the last command (``None`` before any)."""
        self._reset(None)

    def _reset(self, world: World | None) -> None:
        self._previous = world
        self._visited = set() if world is None else {world.robot}
        self.stall = 0
        """Consecutive ticks without progress, up to the current world."""

    def _follows(self, world: World) -> bool:
        """``world`` continues the episode seen so far (the tick after the last world seen)."""
        previous = self._previous
        return not (previous is None or world.tick == 0 or world.tick != previous.tick + 1
                    or world.scenario is not previous.scenario)

    def _progress(self, world: World) -> bool:
        """``world`` (which follows) reached the next waypoint or a cell not visited yet."""
        return world.waypoint_index > self._previous.waypoint_index \
            or world.robot not in self._visited

    def _observe(self, world: World) -> None:
        """Update the episode's history with ``world`` (a new episode when it does not follow)."""
        if not self._follows(world):
            self._reset(world)
            return
        if world.waypoint_index > self._previous.waypoint_index:
            self._visited = {world.robot}
            self.stall = 0
        elif world.robot not in self._visited:
            self._visited.add(world.robot)
            self.stall = 0
        else:
            self.stall += 1
        self._previous = world

    def peek(self, world: World) -> int:
        """The N :meth:`act` would pick at ``world``, without recording ``world``."""
        stall = self.stall + 1 if self._follows(world) and not self._progress(world) else 0
        return self.low if stall >= self.patience else self.high

    def horizon(self) -> int:
        """The N the rule picks for the current world (after :meth:`act` has seen it)."""
        return self.low if self.stall >= self.patience else self.high

    def act(self, world: World) -> str:
        """The command for ``world``: the chosen horizon's model's (shielded) command."""
        self._observe(world)
        n = self.horizon()
        self.last_n = n
        model = self.models[n]
        if self.safety is None:
            return model.act(world)
        return model.act(world, safety=self.safety)


__all__ = ["DEFAULT_PATIENCE", "AdaptivePolicy"]
