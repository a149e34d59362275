"""The Gymnasium environment over one scenario's world (docs/design.md §1; docs/gym.md).

:class:`LearchNavEnv` wraps the pure world model of :mod:`learch.core.world`: ``step`` calls
:func:`learch.core.world.step` and keeps the new frozen :class:`~learch.core.world.World` in
``env.unwrapped.world``, so anything that acts on worlds (a trained
:class:`~learch.learn.learner.Learch`, the scripted demonstrator) can drive the environment,
and the environment's episodes are the library's (``learch.evaluation.rollout_policy``).

* **Actions**: ``Discrete(len(scenario.commands))``; action ``i`` is ``scenario.commands[i]``
  (in :data:`learch.core.world.COMMANDS` order). Commands into a static obstacle or off the map
  are invalid (docs/design.md §1); once the last waypoint is reached only ``stop`` is valid.
  ``info["action_mask"]`` (int8, 1 = valid, for ``action_space.sample(mask=...)``) and
  :meth:`LearchNavEnv.action_masks` (bool, sb3-contrib's ``MaskablePPO``) say which.
* **An invalid action** (``invalid_action="stop"``, the default) is executed as ``stop`` and
  costs :attr:`Rewards.invalid` on top of the tick's reward; ``info["invalid_action"]`` is
  ``True``. A masked learner never picks one; an unmasked one learns to avoid them, and an
  episode never ends because of one. ``invalid_action="raise"`` raises
  :class:`~learch.core.world.InvalidCommand` instead (for debugging a masking policy).
* **Observations**: :mod:`learch.gym.perception` (``window``, ``goal``, ``approach``).
* **Reward** per tick (:class:`Rewards`): ``tick`` always, ``waypoint`` per waypoint reached
  (the last included), ``collision`` per agent collided with (docs/design.md §1: collisions do not
  end the episode), ``invalid`` for an invalid action.
* **Episode end**: ``terminated`` when the last waypoint is reached, ``truncated`` when the
  scenario's horizon passes first (``World.timed_out``). Stepping past either raises
  :class:`gymnasium.error.ResetNeeded`.
* **Reset**: ``reset(seed=..., options={"start": (x, y)})``; without a start the start is drawn
  from ``scenario.starts`` with ``self.np_random``, so a seed fixes it.
* **Speed** (docs/gym.md): when no agent yields to the robot, the agents at every tick are
  fixed by the scenario, and ``step`` reads them from tables computed once from the world
  model (:mod:`learch.gym.tables`) instead of calling :func:`learch.core.world.step`; the
  world is then built on demand (``env.unwrapped.world``, from ``step`` of the world one tick
  earlier). Transitions are the same either way (``precompute=False`` steps the world model
  every tick: the reference path, which scenarios with yielding agents always take).
"""

from __future__ import annotations

import dataclasses
import logging
import operator
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from learch.core.scenario import Scenario, load_scenario
from learch.core.world import InvalidCommand, InvalidStart, Position, World, initial_world
from learch.core.world import step as world_step
from learch.core.world import valid_commands
from learch.gym.perception import WINDOW_CHANNELS, WINDOW_SIZE, Observer
from learch.gym.tables import tables_for
from learch.render.ascii import world_to_ascii
from learch.render.image import render_world

logger = logging.getLogger(__name__)

INVALID_ACTIONS = ("stop", "raise")
"""What :meth:`LearchNavEnv.step` does with an invalid action (module docstring)."""
RESET_OPTIONS = ("start",)


@dataclasses.dataclass(frozen=True)
class Rewards:
    """The reward of one tick is the sum of these terms (module docstring)."""

    waypoint: float = 1.0
    """Per waypoint reached on this tick (the last one included)."""
    collision: float = -1.0
    """Per agent the robot collided with on this tick."""
    tick: float = -0.01
    """Every tick: a small cost of time, so that faster is better."""
    invalid: float = -0.1
    """An invalid action (executed as ``stop``)."""

    def of(self, waypoints: Any, collisions: Any, invalid: Any) -> Any:
        """The reward of a tick that reached ``waypoints`` and ``collisions``: Python numbers,
        or NumPy arrays over copies (the same operations in the same order, so the same bits)."""
        penalty = np.where(invalid, self.invalid, 0.0) if isinstance(invalid, np.ndarray) else (
            self.invalid if invalid else 0.0)
        return self.tick + self.waypoint * waypoints + self.collision * collisions + penalty


class LearchNavEnv(gymnasium.Env):
    """One scenario as a Gymnasium environment (module docstring).

    ``scenario`` is a bundled scenario's name, a path to a scenario file, or a
    :class:`~learch.core.scenario.Scenario`. ``precompute=False`` steps the world model on
    every tick (the reference path) even where tables could.
    """

    metadata = {"render_modes": ["rgb_array", "ansi"], "render_fps": 4}

    def __init__(self, scenario: str | Path | Scenario, render_mode: str | None = None,
                 rewards: Rewards | None = None, invalid_action: str = "stop",
                 precompute: bool = True):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {', '.join(self.metadata['render_modes'])} or None, "
                f"got {render_mode!r}"
            )
        self.invalid_action = checked_invalid_action(invalid_action)
        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        self.render_mode = render_mode
        self.rewards = Rewards() if rewards is None else rewards
        self.commands: tuple[str, ...] = self.scenario.commands
        """The command of each action: action ``i`` is ``commands[i]``."""
        cells, timeline = tables_for(self.scenario)
        self._perception = Observer(self.scenario, cells)
        self.cells = cells
        """The scenario's per-cell tables (:class:`learch.gym.tables.CellTables`)."""
        self.timeline = timeline if precompute else None
        """The agents at every tick (:class:`learch.gym.tables.AgentTimeline`), or ``None``
        on the reference path."""
        self._valid, self._next = cells.valid_rows, cells.next_rows
        self._n_cells, self._goals = len(cells.xy), len(self.scenario.waypoints)
        self._goal_rows = cells.goal.reshape(-1, 2)  # row wi * cells + cell
        self._approach_rows = cells.approach.reshape(-1, len(self.commands))
        self._windows = None if self.timeline is None else self.timeline.windows
        self.action_space = spaces.Discrete(len(self.commands))
        self.observation_space = observation_space(self.scenario)
        self._world: World | None = None
        self._trail: list[Position] = []
        # The fast path's state: cell, tick, waypoint index, collisions, whether it is over,
        # and (cell, waypoint index, command, collisions) of the last step (for the world).
        self._cell = -1
        self._tick = self._wi = self._collisions = 0
        self._over = True
        self._back: tuple[int, int, str, int] | None = None

    # ---------------------------------------------------------------------------------------
    # The world and its commands

    @property
    def world(self) -> World:
        """The current world (a frozen snapshot; a new one after every step)."""
        if self._world is None:
            if self._cell < 0:
                raise ResetNeeded("call reset() before using the environment's world")
            self._world = self._rebuilt_world()
        return self._world

    def command(self, action: Any) -> str:
        """The command of ``action``; ``ValueError`` when it is not in the action space."""
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        return self.commands[int(action)]

    def command_index(self, command: str) -> int:
        """The action of ``command``; ``ValueError`` when the scenario has no such command."""
        if command not in self.commands:
            raise ValueError(
                f"{command!r} is not a command of scenario {self.scenario.name!r} "
                f"(commands: {', '.join(self.commands)})"
            )
        return self.commands.index(command)

    def policy_action(self, policy) -> int:
        """The action a world policy (anything with ``act(world) -> str``) takes now."""
        return self.command_index(policy.act(self.world))

    def action_mask(self) -> np.ndarray:
        """int8 over the actions, 1 where the command is valid now (``info["action_mask"]``)."""
        if self._cell < 0:
            raise ResetNeeded("call reset() before using the environment's world")
        return self.cells.masks[self._n_cells if self._wi == self._goals else self._cell].copy()

    def action_masks(self) -> np.ndarray:
        """bool over the actions, ``True`` where valid: the method ``MaskablePPO`` calls."""
        return self.action_mask().astype(bool)

    # ---------------------------------------------------------------------------------------
    # The Gymnasium API

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict]:
        super().reset(seed=seed)
        start = checked_reset_options(options).get("start")
        if start is None:
            starts = self.scenario.starts
            start = starts[int(self.np_random.integers(len(starts)))]
        world = initial_world(self.scenario, start)
        if world.done:
            raise InvalidStart(
                f"{self.scenario.source}: start: cell [{world.robot[0]}, {world.robot[1]}] "
                "is the last waypoint: the episode would be over before it starts"
            )
        self._set_world(world)
        self._back = None
        self._trail = [world.robot]
        logger.debug("reset %s at %s", self.scenario.name, world.robot)
        return self._observe(), self._info()

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        if self._over:
            self._refuse_step()
        try:
            index = operator.index(action)
        except TypeError:
            index = -1
        if not 0 <= index < len(self.commands):
            index = self.commands.index(self.command(action))  # a 0-d array, or ValueError
        invalid = not self._valid[self._cell][index]
        if invalid:
            if self.invalid_action == "raise":
                self._refuse_invalid(index)
            index = self.cells.stop
        command = self.commands[index]
        if self.timeline is None:
            hits, reached = self._step_world(command)
        else:
            hits, reached = self._step_tables(index, command)
        self._trail.append(self.cells.xy[self._cell])
        reward = float(self.rewards.of(reached, hits, invalid))
        terminated = self._wi == self._goals
        truncated = not terminated and self._tick >= self.scenario.horizon
        self._over = terminated or truncated
        info = self._info()
        info["command"], info["invalid_action"] = command, invalid
        return self._observe(), reward, terminated, truncated, info

    def render(self):
        """``rgb_array``: :func:`learch.render.image.render_world` of the current world, with
        the episode's trail; ``ansi``: :func:`learch.render.ascii.world_to_ascii`."""
        if self.render_mode is None:
            return None
        if self.render_mode == "ansi":
            return world_to_ascii(self.world) + "\n"
        return render_world(self.world, trail=self._trail[:-1])

    # ---------------------------------------------------------------------------------------
    # The two paths

    def _set_world(self, world: World) -> None:
        self._world = world
        self._cell = world.robot[1] * self.cells.width + world.robot[0]
        self._tick, self._wi, self._collisions = world.tick, world.waypoint_index, world.collisions
        self._over = world.over

    def _step_world(self, command: str) -> tuple[int, int]:
        """The reference path's tick: :func:`learch.core.world.step`."""
        before = self._world
        self._set_world(world_step(before, command))
        return len(self._world.collided), self._wi - before.waypoint_index

    def _step_tables(self, index: int, command: str) -> tuple[int, int]:
        """The fast path's tick: ``(collisions, waypoints reached)`` (AgentTimeline)."""
        before, tick, wi = self._cell, self._tick, self._wi
        cell = self._next[before][index]
        hits = int(self.timeline.hits[tick, before, index])
        reached = 1 if cell == self.cells.waypoint_cell[wi] else 0
        self._back = (before, wi, command, hits)
        self._cell, self._tick, self._wi = cell, tick + 1, wi + reached
        self._collisions += hits
        self._world = None
        return hits, reached

    def _rebuilt_world(self) -> World:
        """The fast path's world now: :func:`learch.core.world.step` of the world a tick
        earlier (whose agents are the timeline's), so the world model builds it."""
        before, wi, command, hits = self._back
        tick = self._tick - 1
        earlier = World(scenario=self.scenario, tick=tick, robot=self.cells.xy[before],
                        agents=self.timeline.agents[tick], waypoint_index=wi,
                        collisions=self._collisions - hits)
        return world_step(earlier, command)

    def _observe(self) -> dict[str, np.ndarray]:
        cell, tick = self._cell, self._tick
        if self.timeline is None:
            window = self._perception.window(self._world)
        elif self._windows is not None:
            window = self._windows[tick * self._n_cells + cell].copy()
        else:
            row, col = self.timeline.corner[cell]
            window = self.timeline.scene[tick, :, row:row + WINDOW_SIZE,
                                         col:col + WINDOW_SIZE].copy()
        row = self._wi * self._n_cells + cell
        return {"window": window, "goal": self._goal_rows[row].copy(),
                "approach": self._approach_rows[row].copy()}

    def _info(self) -> dict[str, Any]:
        return {"action_mask": self.cells.masks[self._n_cells if self._wi == self._goals
                                                else self._cell].copy(),
                "tick": self._tick, "robot": self.cells.xy[self._cell],
                "waypoint_index": self._wi, "collisions": self._collisions}

    def _refuse_step(self) -> None:
        if self._cell < 0:
            raise ResetNeeded("call reset() before using the environment's world")
        raise ResetNeeded(
            f"the episode is over ({'terminated' if self.world.done else 'truncated'} "
            f"at tick {self._tick}): call reset()"
        )

    def _refuse_invalid(self, index: int) -> None:
        world = self.world
        raise InvalidCommand(
            f"action {index} ({self.commands[index]!r}) is not valid at tick {world.tick} "
            f"(robot at {world.robot}; valid: {', '.join(valid_commands(world))})"
        )


def checked_invalid_action(value: str) -> str:
    """``value`` if it is one of :data:`INVALID_ACTIONS`, else ``ValueError``."""
    if value not in INVALID_ACTIONS:
        raise ValueError(
            f"invalid_action must be one of {', '.join(INVALID_ACTIONS)}, got {value!r}")
    return value


def checked_reset_options(options: dict[str, Any] | None) -> dict[str, Any]:
    """``reset``'s options as a dict, ``ValueError`` for an unknown one."""
    options = {} if options is None else dict(options)
    unknown = sorted(set(options) - set(RESET_OPTIONS))
    if unknown:
        raise ValueError(
            f"unknown reset option {unknown[0]!r} (allowed: {', '.join(RESET_OPTIONS)})")
    return options


def observation_space(scenario: Scenario) -> spaces.Dict:
    """The observation space of ``scenario``'s environment (:mod:`learch.gym.perception`)."""
    return spaces.Dict({
        "window": spaces.Box(-1, 1, shape=(len(WINDOW_CHANNELS), WINDOW_SIZE, WINDOW_SIZE),
                             dtype=np.int8),
        "goal": spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32),
        "approach": spaces.Box(-1, 1, shape=(len(scenario.commands),), dtype=np.int8),
    })


__all__ = ["INVALID_ACTIONS", "LearchNavEnv", "Rewards", "observation_space"]
