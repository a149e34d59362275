"""The Gymnasium environment over one scenario's world (DESIGN §1; docs/gym.md).

:class:`LearchNavEnv` wraps the pure world model of :mod:`learch.core.world`: ``step`` calls
:func:`learch.core.world.step` and keeps the new frozen :class:`~learch.core.world.World` in
``env.unwrapped.world``, so anything that acts on worlds (a trained
:class:`~learch.learn.learner.Learch`, the scripted demonstrator) can drive the environment,
and the environment's episodes are the library's (``learch.evaluation.rollout_policy``).

* **Actions**: ``Discrete(len(scenario.commands))``; action ``i`` is ``scenario.commands[i]``
  (in :data:`learch.core.world.COMMANDS` order). Commands into a static obstacle or off the map
  are invalid (DESIGN §1); once the last waypoint is reached only ``stop`` is valid.
  ``info["action_mask"]`` (int8, 1 = valid, for ``action_space.sample(mask=...)``) and
  :meth:`LearchNavEnv.action_masks` (bool, sb3-contrib's ``MaskablePPO``) say which.
* **An invalid action** (``invalid_action="stop"``, the default) is executed as ``stop`` and
  costs :attr:`Rewards.invalid` on top of the tick's reward; ``info["invalid_action"]`` is
  ``True``. A masked learner never picks one; an unmasked one learns to avoid them, and an
  episode never ends because of one. ``invalid_action="raise"`` raises
  :class:`~learch.core.world.InvalidCommand` instead (for debugging a masking policy).
* **Observations**: :mod:`learch.gym.perception` (``window``, ``goal``, ``approach``).
* **Reward** per tick (:class:`Rewards`): ``tick`` always, ``waypoint`` per waypoint reached
  (the last included), ``collision`` per agent collided with (DESIGN §1: collisions do not
  end the episode), ``invalid`` for an invalid action.
* **Episode end**: ``terminated`` when the last waypoint is reached, ``truncated`` when the
  scenario's horizon passes first (``World.timed_out``). Stepping past either raises
  :class:`gymnasium.error.ResetNeeded`.
* **Reset**: ``reset(seed=..., options={"start": (x, y)})``; without a start the start is drawn
  from ``scenario.starts`` with ``self.np_random``, so a seed fixes it.
"""

from __future__ import annotations

import dataclasses
import logging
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
from learch.gym.perception import WINDOW_CHANNELS, WINDOW_SIZE, Perception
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


class LearchNavEnv(gymnasium.Env):
    """One scenario as a Gymnasium environment (module docstring).

    ``scenario`` is a bundled scenario's name, a path to a scenario file, or a
    :class:`~learch.core.scenario.Scenario`.
    """

    metadata = {"render_modes": ["rgb_array", "ansi"], "render_fps": 4}

    def __init__(self, scenario: str | Path | Scenario, render_mode: str | None = None,
                 rewards: Rewards | None = None, invalid_action: str = "stop"):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {', '.join(self.metadata['render_modes'])} or None, "
                f"got {render_mode!r}"
            )
        if invalid_action not in INVALID_ACTIONS:
            raise ValueError(
                f"invalid_action must be one of {', '.join(INVALID_ACTIONS)}, got {invalid_action!r}"
            )
        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        self.render_mode = render_mode
        self.rewards = Rewards() if rewards is None else rewards
        self.invalid_action = invalid_action
        self.commands: tuple[str, ...] = self.scenario.commands
        """The command of each action: action ``i`` is ``commands[i]``."""
        self._perception = Perception(self.scenario)
        self.action_space = spaces.Discrete(len(self.commands))
        self.observation_space = observation_space(self.scenario)
        self._world: World | None = None
        self._trail: list[Position] = []

    # ---------------------------------------------------------------------------------------
    # The world and its commands

    @property
    def world(self) -> World:
        """The current world (a frozen snapshot; a new one after every step)."""
        if self._world is None:
            raise ResetNeeded("call reset() before using the environment's world")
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
        valid = valid_commands(self.world)
        return np.array([command in valid for command in self.commands], dtype=np.int8)

    def action_masks(self) -> np.ndarray:
        """bool over the actions, ``True`` where valid: the method ``MaskablePPO`` calls."""
        return self.action_mask().astype(bool)

    # ---------------------------------------------------------------------------------------
    # The Gymnasium API

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict]:
        super().reset(seed=seed)
        options = {} if options is None else dict(options)
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(
                f"unknown reset option {unknown[0]!r} (allowed: {', '.join(RESET_OPTIONS)})"
            )
        start = options.get("start")
        if start is None:
            starts = self.scenario.starts
            start = starts[int(self.np_random.integers(len(starts)))]
        world = initial_world(self.scenario, start)
        if world.done:
            raise InvalidStart(
                f"{self.scenario.source}: start: cell [{world.robot[0]}, {world.robot[1]}] "
                "is the last waypoint: the episode would be over before it starts"
            )
        self._world = world
        self._trail = [world.robot]
        logger.debug("reset %s at %s", self.scenario.name, world.robot)
        return self._perception.observe(world), self._info(world)

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        before = self.world
        if before.over:
            raise ResetNeeded(
                f"the episode is over ({'terminated' if before.done else 'truncated'} "
                f"at tick {before.tick}): call reset()"
            )
        command = self.command(action)
        invalid = command not in valid_commands(before)
        if invalid:
            if self.invalid_action == "raise":
                raise InvalidCommand(
                    f"action {int(action)} ({command!r}) is not valid at tick {before.tick} "
                    f"(robot at {before.robot}; valid: {', '.join(valid_commands(before))})"
                )
            command = "stop"
        after = world_step(before, command)
        self._world = after
        self._trail.append(after.robot)
        rewards = self.rewards
        reward = (
            rewards.tick
            + rewards.waypoint * (after.waypoint_index - before.waypoint_index)
            + rewards.collision * len(after.collided)
            + (rewards.invalid if invalid else 0.0)
        )
        info = self._info(after, invalid_action=invalid, command=command)
        return self._perception.observe(after), float(reward), after.done, after.timed_out, info

    def render(self):
        """``rgb_array``: :func:`learch.render.image.render_world` of the current world, with
        the episode's trail; ``ansi``: :func:`learch.render.ascii.world_to_ascii`."""
        if self.render_mode is None:
            return None
        if self.render_mode == "ansi":
            return world_to_ascii(self.world) + "\n"
        return render_world(self.world, trail=self._trail[:-1])

    def _info(self, world: World, invalid_action: bool = False,
              command: str | None = None) -> dict[str, Any]:
        info: dict[str, Any] = {
            "action_mask": self.action_mask(),
            "tick": world.tick,
            "robot": world.robot,
            "waypoint_index": world.waypoint_index,
            "collisions": world.collisions,
        }
        if command is not None:
            info["command"] = command
            info["invalid_action"] = invalid_action
        return info


def observation_space(scenario: Scenario) -> spaces.Dict:
    """The observation space of ``scenario``'s environment (:mod:`learch.gym.perception`)."""
    return spaces.Dict({
        "window": spaces.Box(-1, 1, shape=(len(WINDOW_CHANNELS), WINDOW_SIZE, WINDOW_SIZE),
                             dtype=np.int8),
        "goal": spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32),
        "approach": spaces.Box(-1, 1, shape=(len(scenario.commands),), dtype=np.int8),
    })


__all__ = ["INVALID_ACTIONS", "LearchNavEnv", "Rewards", "observation_space"]
