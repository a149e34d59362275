"""Hypothesis strategies for the learner's tests: random small worlds and random log-costmaps."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from learch.core.scenario import AgentSpec, AheadMotion, Scenario, ScriptMotion
from learch.core.world import COMMANDS, DELTAS, World, initial_world, step, valid_commands
from learch.learn.model import LogCostmap, Round


def _walk(draw, free: set, start, length: int) -> str:
    """A script that keeps to free cells, returning to its start (safe to loop)."""
    moves, cell = [], start
    for _ in range(length):
        letter = draw(st.sampled_from("UDLRS"))
        command = {"U": "up", "D": "down", "L": "left", "R": "right", "S": "stop"}[letter]
        target = (cell[0] + DELTAS[command][0], cell[1] + DELTAS[command][1])
        if target in free:
            moves.append(letter)
            cell = target
        else:
            moves.append("S")
    back = {"U": "D", "D": "U", "L": "R", "R": "L", "S": "S"}
    return "".join(moves) + "".join(back[m] for m in reversed(moves))


@st.composite
def random_worlds(draw) -> World:
    width = draw(st.integers(2, 5))
    height = draw(st.integers(2, 5))
    cells = [(x, y) for y in range(height) for x in range(width)]
    obstacles = np.zeros((height, width), dtype=bool)
    for x, y in cells:
        obstacles[y, x] = draw(st.integers(0, 99)) < 20
    free = [c for c in cells if not obstacles[c[1], c[0]]]
    if len(free) < 3:
        obstacles[:] = False
        free = cells
    start = draw(st.sampled_from(free))
    waypoints = [draw(st.sampled_from([c for c in free if c != start]))]
    if draw(st.booleans()):
        waypoints.append(draw(st.sampled_from([c for c in free if c != waypoints[-1]])))
    agents, taken = [], {start}
    for i in range(draw(st.integers(0, 3))):
        spots = [c for c in free if c not in taken]
        if not spots:
            break
        position = draw(st.sampled_from(spots))
        taken.add(position)
        if draw(st.booleans()):
            motion = ScriptMotion(moves=_walk(draw, set(free), position, draw(st.integers(0, 4))),
                                  loop=draw(st.booleans()))
        else:
            motion = AheadMotion(direction=draw(st.sampled_from(["up", "left", "right", "down"])),
                                 period=draw(st.integers(1, 3)), phase=draw(st.integers(0, 2)),
                                 yields=draw(st.booleans()), respawn=draw(st.booleans()))
        agents.append(AgentSpec(f"a{i}", position, motion))
    commands = [c for c in COMMANDS if c == "stop" or draw(st.integers(0, 9)) < 8]
    edges = frozenset(e for e in ("top", "bottom", "left", "right") if draw(st.booleans()))
    scenario = Scenario(
        name="random", description="", obstacles=obstacles, starts=(start,),
        waypoints=tuple(waypoints), agents=tuple(agents), commands=tuple(commands),
        open_edges=edges, horizon=30,
    )
    world = initial_world(scenario, start)
    for _ in range(draw(st.integers(0, 4))):
        world = step(world, draw(st.sampled_from(valid_commands(world))))
    return world


THRESHOLDS = (-1.5, -1.0, -0.5, 0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.5, 9.5, 10.0)


@st.composite
def random_models(draw, n_steps: int, step_dim: int) -> LogCostmap:
    rounds = []
    for _ in range(draw(st.integers(0, 4))):
        count = draw(st.integers(1, 6))
        weights = np.array([draw(st.integers(1, 9)) for _ in range(count)], dtype=float)
        rounds.append(Round(
            eta=draw(st.sampled_from([1.0, 0.5, 0.3, 1 / 3])),
            feature=np.array([draw(st.integers(0, n_steps * step_dim - 1)) for _ in range(count)]),
            threshold=np.array([draw(st.sampled_from(THRESHOLDS)) for _ in range(count)]),
            left=np.array([draw(st.sampled_from([-1.0, 1.0])) for _ in range(count)]),
            right=np.array([draw(st.sampled_from([-1.0, 1.0])) for _ in range(count)]),
            weight=weights / weights.sum(),
        ))
    return LogCostmap(n_steps, step_dim, tuple(rounds))


@st.composite
def random_shared_models(draw, n_steps: int, step_dim: int) -> LogCostmap:
    """A step-shared log-costmap: random per-step rounds, each replicated over the steps."""
    from learch.learn.model import replicate_round

    per_step = draw(random_models(1, step_dim))
    rounds = tuple(replicate_round(r, n_steps, step_dim) for r in per_step.rounds)
    return LogCostmap(n_steps, step_dim, rounds)
