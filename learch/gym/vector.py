"""Many copies of one scenario stepped together with NumPy (docs/gym.md, "Many copies at once").

``gymnasium.make_vec("learch-nav/complex-v0", num_envs=1024)`` (the ids' ``vector_entry_point``,
:func:`make_vector_env`) gives a :class:`LearchNavVectorEnv`: each copy is a
:class:`~learch.gym.env.LearchNavEnv`, and every array it returns (observations, rewards,
terminations, truncations, the info and its ``_key`` masks) holds the very values, dtypes and
bits ``gymnasium.make_vec(..., vectorization_mode="sync")`` returns for the same seeds and
actions (a test checks 10,000 transitions of every bundled scenario). It resets a finished copy
on the next step (``AutoresetMode.NEXT_STEP``, Gymnasium's default): that step ignores the
copy's action and returns its first observation with reward 0.

The copies step in arrays over the tables of :mod:`learch.gym.tables`, so only scenarios whose
agents ignore the robot can be batched; for one whose agents yield to the robot,
:func:`make_vector_env` returns a ``SyncVectorEnv`` of single environments (the same
transitions, at the single environment's speed).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, SyncVectorEnv, VectorEnv
from gymnasium.vector.utils import batch_space
from gymnasium.wrappers import TimeLimit

from learch.core.scenario import Scenario, load_scenario
from learch.core.world import InvalidCommand, InvalidStart, initial_world
from learch.gym.env import LearchNavEnv, Rewards, checked_invalid_action, checked_reset_options
from learch.gym.env import observation_space as single_observation_space
from learch.gym.tables import WINDOW_SIZE, tables_for, tabulable



def make_vector_env(num_envs: int, scenario: str | Path | Scenario,
                    max_episode_steps: int | None = None, **kwargs: Any) -> VectorEnv:
    """``num_envs`` copies of ``scenario``: a :class:`LearchNavVectorEnv`, or a
    ``SyncVectorEnv`` of :class:`~learch.gym.env.LearchNavEnv` when its agents yield to the
    robot (module docstring). ``kwargs`` are the single environment's (``rewards``,
    ``invalid_action``); ``max_episode_steps`` truncates as ``gymnasium.make``'s does."""
    scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if tabulable(scenario):
        return LearchNavVectorEnv(num_envs, scenario, max_episode_steps=max_episode_steps,
                                  **kwargs)

    def single() -> gymnasium.Env:
        env = LearchNavEnv(scenario, **kwargs)
        return env if max_episode_steps is None else TimeLimit(env, max_episode_steps)

    return SyncVectorEnv([single for _ in range(num_envs)])


class LearchNavVectorEnv(VectorEnv):
    """``num_envs`` copies of one scenario in NumPy arrays (module docstring)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int, scenario: str | Path | Scenario,
                 rewards: Rewards | None = None, invalid_action: str = "stop",
                 max_episode_steps: int | None = None, render_mode: str | None = None):
        if render_mode is not None:
            raise ValueError("the batched environment does not render: "
                             "use gymnasium.make_vec(..., vectorization_mode='sync')")
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        self.cells, self.timeline = tables_for(self.scenario)
        if self.timeline is None:
            raise ValueError(f"{self.scenario.source}: agents yield to the robot (or the world "
                             "is too large to tabulate): use make_vector_env")
        self.num_envs, self.render_mode = num_envs, None
        self.rewards = Rewards() if rewards is None else rewards
        self.invalid_action = checked_invalid_action(invalid_action)
        self.max_episode_steps = max_episode_steps
        self.commands = self.scenario.commands
        self.single_observation_space = single_observation_space(self.scenario)
        self.single_action_space = spaces.Discrete(len(self.commands))
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._setup_tables()
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._cell = np.full(num_envs, -1, dtype=np.int64)
        self._tick = np.zeros(num_envs, dtype=np.int64)
        self._wi = np.zeros(num_envs, dtype=np.int64)
        self._collisions = np.zeros(num_envs, dtype=np.int64)
        self._autoreset = np.zeros(num_envs, dtype=bool)

    def _setup_tables(self) -> None:
        cells, timeline, scenario = self.cells, self.timeline, self.scenario
        n_cells, n_actions = cells.valid.shape
        self._goals = len(scenario.waypoints)
        self._waypoint_cell = np.array(cells.waypoint_cell, dtype=np.int64)
        self._xy = np.empty(n_cells, dtype=object)
        self._xy[:] = cells.xy
        self._command_names = np.array(self.commands, dtype=object)
        self._masks = cells.masks
        # Hits of (tick, cell, action) and cells after (cell, action) flat: one gather each.
        self._hits = timeline.hits.reshape(-1)
        self._next = cells.next_cell.reshape(-1)
        self._valid = cells.valid.reshape(-1)
        self._scene = timeline.scene.reshape(len(timeline.scene), -1)
        self._windows = None if timeline.windows is None else timeline.windows.reshape(
            len(timeline.windows), -1)
        self._goal = cells.goal.reshape(-1, 2)
        self._approach = cells.approach.reshape(-1, n_actions)
        self._starts = []
        for start in scenario.starts:
            world = initial_world(scenario, start)
            self._starts.append((world.robot[1] * cells.width + world.robot[0],
                                 world.waypoint_index, world.done, start))

    # ---------------------------------------------------------------------------------------
    # The Gymnasium vector API

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict]:
        if seed is None:
            seed = [None] * self.num_envs
        elif isinstance(seed, int):
            seed = [seed + i for i in range(self.num_envs)]
        if len(seed) != self.num_envs:
            raise ValueError(f"If seeds are passed as a list the length must match "
                             f"num_envs={self.num_envs} but got length={len(seed)}.")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        options = checked_reset_options(options)
        copies = np.arange(self.num_envs) if mask is None else self._checked_reset_mask(mask)
        for i in copies.tolist():
            if seed[i] is not None:
                self._rngs[i] = seeding.np_random(seed[i])[0]
        self._restart(copies, options.get("start"))
        self._autoreset[copies] = False
        info = self._info()
        if mask is not None:  # as SyncVectorEnv: the info of the copies reset only
            for key in [key for key in info if not key.startswith("_")]:
                info[key][~mask] = None if info[key].dtype == object else 0
                info[f"_{key}"] = mask.copy()
        return self._observe(), info

    def step(self, actions: Any) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray,
                                          np.ndarray, dict]:
        if self._cell[0] < 0:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        actions = self._checked(actions)
        restarting = self._autoreset
        stepping = ~restarting
        if restarting.any():
            self._restart(np.flatnonzero(restarting), None)
        before, tick, wi = self._cell, self._tick, self._wi
        n_actions = len(self.commands)
        slot = before * n_actions + actions
        valid = self._valid.take(slot) == 1
        invalid = stepping & ~valid
        if self.invalid_action == "raise" and invalid.any():
            self._refuse_invalid(int(np.flatnonzero(invalid)[0]), actions)
        slot = np.where(valid, slot, before * n_actions + self.cells.stop)
        cell = np.where(stepping, self._next.take(slot), before)
        at = np.minimum(tick, self.scenario.horizon - 1) * len(self._next) + slot
        hits = np.where(stepping, self._hits.take(at), 0).astype(np.int64)
        reached = (cell == self._waypoint_cell.take(wi)) & stepping
        self._cell, self._tick, self._wi = cell, tick + stepping, wi + reached
        self._collisions = self._collisions + hits
        rewards = np.where(stepping, self.rewards.of(reached.astype(np.int64), hits, invalid), 0.0)
        terminated = self._wi == self._goals
        truncated = (~terminated & (self._tick >= self.scenario.horizon)) & stepping
        if self.max_episode_steps is not None:
            truncated |= stepping & (self._tick >= self.max_episode_steps)
        terminated &= stepping
        self._autoreset = terminated | truncated
        info = self._info()
        if stepping.any():
            command = np.full(self.num_envs, None, dtype=object)
            command[stepping] = self._command_names[(slot % n_actions)[stepping]]
            info.update(command=command, _command=stepping.copy(),
                        invalid_action=invalid, _invalid_action=stepping.copy())
        return self._observe(), rewards.astype(np.float64), terminated, truncated, info

    # ---------------------------------------------------------------------------------------
    # Internals

    def _checked(self, actions: Any) -> np.ndarray:
        array = np.asarray(actions)
        if (array.shape != (self.num_envs,) or array.dtype.kind not in "iu"
                or array.min() < 0 or array.max() >= len(self.commands)):
            raise ValueError(f"actions {actions!r} are not in {self.action_space}")
        return array.astype(np.int64, copy=False)

    def _checked_reset_mask(self, mask: Any) -> np.ndarray:
        """The copies ``options["reset_mask"]`` resets (SyncVectorEnv's checks and words)."""
        if not isinstance(mask, np.ndarray):
            raise TypeError(f"`options['reset_mask']` must be a numpy array, got {type(mask)}")
        if mask.shape != (self.num_envs,) or mask.dtype != np.bool_ or not mask.any():
            raise ValueError(f"`options['reset_mask']` must be a boolean array of shape "
                             f"({self.num_envs},) with at least one True value, got {mask!r}")
        if (self._cell[~mask] < 0).any():
            raise gymnasium.error.ResetNeeded("reset every copy before resetting some")
        return np.flatnonzero(mask)

    def _restart(self, copies: np.ndarray, start: Any) -> None:
        """Copies ``copies`` at tick 0: at ``start``, or each at a start drawn from its own
        generator (as :meth:`LearchNavEnv.reset` draws)."""
        if start is not None:
            world = initial_world(self.scenario, start)
            chosen = [(world.robot[1] * self.cells.width + world.robot[0],
                       world.waypoint_index, world.done, world.robot)] * len(copies)
        else:
            chosen = []
            for i in copies.tolist():
                if self._rngs[i] is None:
                    self._rngs[i] = seeding.np_random()[0]
                chosen.append(self._starts[int(self._rngs[i].integers(len(self._starts)))])
        for cell, wi, done, robot in chosen:
            if done:
                raise InvalidStart(
                    f"{self.scenario.source}: start: cell [{robot[0]}, {robot[1]}] "
                    "is the last waypoint: the episode would be over before it starts")
        self._cell[copies] = [c[0] for c in chosen]
        self._wi[copies] = [c[1] for c in chosen]
        self._tick[copies] = 0
        self._collisions[copies] = 0

    def _observe(self) -> dict[str, np.ndarray]:
        cell, n_cells = self._cell, len(self._xy)
        if self._windows is not None:
            window = self._windows.take(self._tick * n_cells + cell, axis=0)
        else:
            window = self._scene[self._tick[:, None], self.timeline.window_index[cell]]
        row = self._wi * n_cells + cell  # NumPy's take is much faster than [] on rows
        return {"window": window.reshape(self.num_envs, 3, WINDOW_SIZE, WINDOW_SIZE),
                "goal": self._goal.take(row, axis=0), "approach": self._approach.take(row, axis=0)}

    def _info(self) -> dict[str, Any]:
        done = self._wi == self._goals
        info = {"action_mask": self._masks.take(np.where(done, len(self._xy), self._cell), axis=0),
                "tick": self._tick.copy(), "robot": self._xy.take(self._cell),
                "waypoint_index": self._wi.copy(), "collisions": self._collisions.copy()}
        every = np.ones(self.num_envs, dtype=bool)
        for key in list(info):
            info[f"_{key}"] = every.copy()
        return info

    def _refuse_invalid(self, copy: int, actions: np.ndarray) -> None:
        x, y = self.cells.xy[self._cell[copy]]
        valid = [c for c, ok in zip(self.commands, self.cells.valid[self._cell[copy]]) if ok]
        raise InvalidCommand(
            f"copy {copy}: action {actions[copy]} ({self.commands[actions[copy]]!r}) is not "
            f"valid at tick {self._tick[copy]} (robot at {(x, y)}; valid: {', '.join(valid)})")


__all__ = ["LearchNavVectorEnv", "make_vector_env"]
