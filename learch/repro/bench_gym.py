"""The Gymnasium figures of ``learch-nav bench`` (docs/gym.md, "Speed").

In one run, each environment made as users make it (``gymnasium.make``, with its wrappers):

* ``single``: ``learch-nav/complex-v0`` (the fast path) stepped with masked random actions,
  resetting at each episode's end, beside ``reference`` (the same id with ``precompute=False``:
  :func:`learch.core.world.step` every tick, as before the fast path) and ``do_nothing``, a
  Gymnasium environment with the same spaces that returns fresh zero observations and an info
  with an action mask and does nothing else: the floor of the interface. Rounds of the three
  alternate; each figure is the median steps/s over the rounds, and the ratios are of medians.
* ``vector``: ``gymnasium.make_vec("learch-nav/complex-v0", num_envs=1024)`` (the vector entry
  point, :mod:`learch.gym.vector`) with masked random actions drawn in arrays, beside
  ``vectorization_mode="sync"`` (a ``SyncVectorEnv`` of :data:`SYNC_COPIES` single
  environments) in the same run; steps/s counts every copy's step.

The masked random policy is the same for every single environment: a uniform choice among the
mask's valid actions, from a block of pre-drawn uniforms and a table of the valid actions of
each mask seen (``env.action_space.sample(mask=...)`` alone costs more than the do-nothing
environment's whole step: it is reported once, ``sample_mask``, for comparison).
Everything runs in this one process, on one core. Each figure is given per second of this
process's CPU time (``time.process_time``: what one core does, whatever else the machine runs)
and per wall-clock second; the targets are judged on the first, and ``load_average`` records
the machine's load at the end of the run.
"""

from __future__ import annotations

import os
import statistics
import time
from typing import Callable

import numpy as np

SCENARIO = "complex"
COPIES = 1024
SYNC_COPIES = 64
"""Copies of the sync reference: its cost per copy-step does not fall with more copies."""
FULL = {"steps": 40_000, "rounds": 5, "vector_steps": 300, "sync_steps": 100,
        "reference_steps": 5_000}
QUICK = {"steps": 500, "rounds": 1, "vector_steps": 5, "sync_steps": 3, "reference_steps": 200}
TARGETS = (
    ("single_steps_per_s", "learch-nav/complex-v0, masked random (steps/s)", ">=", 50_000.0),
    ("vector_steps_per_s", f"make_vec, {COPIES:,} copies (steps/s)", ">=", 1_000_000.0),
)


class MaskedRandom:
    """A uniform choice among the valid actions of an int8 mask (module docstring)."""

    def __init__(self, seed: int, block: int = 65_536):
        self._rng = np.random.default_rng(seed)
        self._block = block
        self._uniforms: list[float] = []
        self._valid: dict[bytes, tuple[int, ...]] = {}

    def __call__(self, mask: np.ndarray) -> int:
        key = mask.tobytes()
        valid = self._valid.get(key)
        if valid is None:
            valid = self._valid[key] = tuple(int(i) for i in np.flatnonzero(mask))
        if not self._uniforms:
            self._uniforms = self._rng.random(self._block).tolist()
        return valid[int(self._uniforms.pop() * len(valid))]

    def batch(self, masks: np.ndarray) -> np.ndarray:
        """One choice per row of ``masks`` (copies, actions)."""
        counts = masks.sum(axis=1)
        picks = (self._rng.random(len(masks)) * counts).astype(np.int64)
        return (masks.cumsum(axis=1) > picks[:, None]).argmax(axis=1)


def _do_nothing_env():
    import gymnasium

    from learch.core.scenario import load_scenario
    from learch.gym.env import observation_space

    space = observation_space(load_scenario(SCENARIO))

    class DoNothing(gymnasium.Env):
        observation_space = space
        action_space = gymnasium.spaces.Discrete(space["approach"].shape[0])
        _zeros = {key: np.zeros(box.shape, box.dtype) for key, box in space.items()}
        _mask = np.ones(action_space.n, dtype=np.int8)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return self._observe(), {"action_mask": self._mask.copy()}

        def step(self, action):
            return self._observe(), 0.0, False, False, {"action_mask": self._mask.copy()}

        def _observe(self):
            return {key: value.copy() for key, value in self._zeros.items()}

    if "learch-nav-bench/DoNothing-v0" not in gymnasium.registry:
        gymnasium.register("learch-nav-bench/DoNothing-v0", entry_point=DoNothing)
    return gymnasium.make("learch-nav-bench/DoNothing-v0")


def _rates(steps: int, began: tuple[float, float]) -> dict[str, float]:
    """Steps per wall-clock second and per CPU second of this process since ``began``."""
    wall, cpu = time.perf_counter() - began[0], time.process_time() - began[1]
    return {"wall": steps / wall, "cpu": steps / max(cpu, 1e-9)}


def _clocks() -> tuple[float, float]:
    return time.perf_counter(), time.process_time()


def _steps_per_s(env, steps: int, policy: Callable, seed: int) -> dict[str, float]:
    obs, info = env.reset(seed=seed)
    began = _clocks()
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(policy(info["action_mask"]))
        if terminated or truncated:
            obs, info = env.reset()
    return _rates(steps, began)


def _vector_steps_per_s(env, steps: int, policy: MaskedRandom, seed: int) -> dict[str, float]:
    obs, info = env.reset(seed=seed)
    began = _clocks()
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(policy.batch(info["action_mask"]))
    return _rates(steps * env.num_envs, began)


def _medians(rounds: list[dict[str, float]]) -> dict[str, float]:
    return {clock: statistics.median(r[clock] for r in rounds) for clock in ("wall", "cpu")}


def gym_section(quick: bool = False, seed: int = 0,
                progress: Callable[[str], None] = lambda message: None) -> dict:
    """:func:`run_gym_benchmark`, or why it was skipped (gymnasium is an optional extra)."""
    try:
        import gymnasium  # noqa: F401
    except ImportError:
        return {"skipped": "gymnasium is not installed (pip install 'learch-nav[gym]')"}
    return run_gym_benchmark(quick, seed, progress)


def run_gym_benchmark(quick: bool = False, seed: int = 0,
                      progress: Callable[[str], None] = lambda message: None) -> dict:
    """Every Gymnasium figure (module docstring); JSON-ready."""
    import gymnasium

    import learch.gym  # noqa: F401  (registers the ids)

    settings = QUICK if quick else FULL
    env_id = f"learch-nav/{SCENARIO}-v0"
    envs = {"single": gymnasium.make(env_id), "do_nothing": _do_nothing_env(),
            "reference": gymnasium.make(env_id, precompute=False)}
    rounds: dict[str, list[dict[str, float]]] = {name: [] for name in envs}
    progress(f"Gymnasium: {env_id}, the reference path and a do-nothing env, "
             f"{settings['rounds']} alternating rounds")
    for index in range(settings["rounds"]):
        for name, env in envs.items():
            steps = settings["reference_steps" if name == "reference" else "steps"]
            rounds[name].append(_steps_per_s(env, steps, MaskedRandom(seed + index), seed + index))
    single = {name: _medians(values) for name, values in rounds.items()}
    sample_env = envs["single"]
    sample_env.action_space.seed(seed)
    single["sample_mask"] = _steps_per_s(
        sample_env, settings["reference_steps"],
        lambda mask: sample_env.action_space.sample(mask=mask), seed)
    progress(f"Gymnasium: make_vec over {COPIES} copies, vector entry point and sync")
    vector = {"copies": COPIES, "sync_copies": SYNC_COPIES}
    for mode, steps, copies in (("vector_entry_point", "vector_steps", COPIES),
                                ("sync", "sync_steps", SYNC_COPIES)):
        env = gymnasium.make_vec(env_id, num_envs=copies, vectorization_mode=mode)
        vector[mode] = _vector_steps_per_s(env, settings[steps], MaskedRandom(seed), seed)
    result = {
        "scenario": SCENARIO, "rounds": settings["rounds"], "single": single,
        "single_rounds": rounds, "vector": vector, "load_average": list(os.getloadavg()),
        "ratios": {clock: {
            "single_over_do_nothing": single["single"][clock] / single["do_nothing"][clock],
            "single_over_reference": single["single"][clock] / single["reference"][clock],
            "vector_over_sync": vector["vector_entry_point"][clock] / vector["sync"][clock],
        } for clock in ("wall", "cpu")},
    }
    measured = {"single_steps_per_s": single["single"]["cpu"],
                "vector_steps_per_s": vector["vector_entry_point"]["cpu"]}
    result["targets"] = [
        {"name": name, "what": what, "target": f"{op} {bound:g}", "measured": measured[name],
         "met": None if quick else bool(measured[name] >= bound)}
        for name, what, op, bound in TARGETS
    ]
    return result


def format_gym(gym: dict) -> list[str]:
    """The Gymnasium lines of the bench table."""
    if "skipped" in gym:
        return [f"Gymnasium: skipped: {gym['skipped']}"]
    single, vector = gym["single"], gym["vector"]
    load = ", ".join(f"{value:.2f}" for value in gym["load_average"])
    lines = [f"Gymnasium on {gym['scenario']}, masked random actions, median of {gym['rounds']} "
             f"rounds, steps per CPU second (per wall-clock second); load average {load}"]

    def pair(figure: dict) -> str:
        return f"{figure['cpu']:,.0f} ({figure['wall']:,.0f})"

    ratios = gym["ratios"]["cpu"]
    lines.append(f"  learch-nav/{gym['scenario']}-v0 {pair(single['single'])}; do-nothing env "
                 f"{pair(single['do_nothing'])}, ratio {ratios['single_over_do_nothing']:.2f}; "
                 f"reference path (world.step every tick) {pair(single['reference'])}, "
                 f"fast / reference {ratios['single_over_reference']:.1f}")
    lines.append(f"  the same with env.action_space.sample(mask=...) as the policy: "
                 f"{pair(single['sample_mask'])}")
    lines.append(f"  make_vec over {vector['copies']:,} copies: vector entry point "
                 f"{pair(vector['vector_entry_point'])}, sync ({vector['sync_copies']} copies) "
                 f"{pair(vector['sync'])}, "
                 f"entry point / sync {ratios['vector_over_sync']:.0f}")
    return lines


__all__ = ["MaskedRandom", "TARGETS", "format_gym", "gym_section", "run_gym_benchmark"]
