"""Collisions of predicted steps: the ``collision`` feature group and the counts the shield reads.

docs/design.md §1 and §7. A step of the robot collides with an agent when, after the tick, they stand on
the same cell, or they swapped cells during it (:func:`learch.core.world.step` counts them in
``World.collisions``). The predicted worlds of a candidate sequence hold its collisions; the
safety shield at acting time (:mod:`learch.learn.search`) and the ``train_safety`` filter
(:mod:`learch.learn.training_set`) count them per candidate, and the ``collision`` group lets a
model learn their cost.

A step whose world before is already done collides with nothing here: the episode is over (the
evaluation stops at the last waypoint), and its features are the constant vector of a finished
step anyway (:mod:`learch.learn.features`).

Vectorised counts (:func:`collision_counts`) come from the agent layers built with the agents
before the step (``AgentLayer.count`` and ``AgentLayer.arrivals``): agents on the robot's new
cell, plus agents that moved from the robot's new cell into its old one (a swap).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from learch.core.world import COMMANDS, DELTAS, Agent
from learch.learn.feature_groups import PAD, AgentLayer, FeatureGroup, Steps, register

_MOVE_OF_DELTA = {DELTAS[c]: i for i, c in enumerate(COMMANDS) if c != "stop"}
"""A unit move (dx, dy) -> the COMMANDS index with that delta."""


def agent_grids(types: np.ndarray, agents: Sequence[Agent],
                previous: Sequence[Agent] | None) -> tuple[np.ndarray, np.ndarray | None]:
    """``(count, arrivals)`` of :class:`learch.learn.feature_groups.AgentLayer` for ``agents``
    (the world after a tick) and ``previous`` (the same agents before it; ``None``: no arrivals)."""
    count = np.zeros(types.shape, dtype=np.int8)
    for agent in agents:
        count[agent.position[1] + PAD, agent.position[0] + PAD] += 1
    if previous is None:
        return count, None
    arrivals = np.zeros((len(COMMANDS),) + types.shape, dtype=np.int8)
    before = {agent.index: agent.position for agent in previous}
    for agent in agents:
        x, y = agent.position
        old = before.get(agent.index)
        if old is None:
            continue
        move = _MOVE_OF_DELTA.get((old[0] - x, old[1] - y))
        if move is not None:  # came from the neighbour (x, y) + DELTAS[COMMANDS[move]]
            arrivals[move, y + PAD, x + PAD] += 1
    return count, arrivals


def collision_counts(layers: Sequence[AgentLayer], layer_index: np.ndarray,
                     robot_before: np.ndarray, robot_after: np.ndarray,
                     command: np.ndarray) -> np.ndarray:
    """int16 (E,): collisions of ``E`` steps (``command`` COMMANDS indices; the arguments are
    those of :class:`learch.learn.feature_groups.Steps`); done steps are not masked here."""
    if any(layer.arrivals is None for layer in layers):
        raise ValueError("collision counts need agent layers built with the agents before the "
                         "step (Featurizer.layer(agents, previous))")
    n = len(layer_index)
    if n == 0:
        return np.zeros(0, dtype=np.int16)
    li = np.asarray(layer_index, dtype=np.intp)
    ax = np.asarray(robot_after[:, 0], dtype=np.intp) + PAD
    ay = np.asarray(robot_after[:, 1], dtype=np.intp) + PAD
    bx = np.asarray(robot_before[:, 0], dtype=np.intp) + PAD
    by = np.asarray(robot_before[:, 1], dtype=np.intp) + PAD
    counts = np.stack([layer.count for layer in layers])
    arrivals = np.stack([layer.arrivals for layer in layers])
    same_cell = counts[li, ay, ax].astype(np.int16)
    # An agent that came into the robot's old cell from its new one: the robot's move's delta
    # is the agent's (old - new), i.e. it arrived "from (x, y) + DELTAS[command]".
    swapped = arrivals[li, np.asarray(command, dtype=np.intp), by, bx].astype(np.int16)
    return same_cell + swapped


@register
class Collision(FeatureGroup):
    """1 when the step collides with an agent (same cell after it, or swapped cells), else 0."""

    name = "collision"

    @classmethod
    def names(cls, scenario) -> list[str]:
        return ["collision"]

    def reference(self, before, command, after) -> list[float]:
        return [1.0 if after.collisions > before.collisions else 0.0]

    def vectorised(self, steps: Steps) -> np.ndarray:
        counts = collision_counts(steps.layers, steps.layer_index, steps.robot_before,
                                  steps.robot_after, steps.command)
        return (counts > 0).astype(np.int8)[:, None]


__all__ = ["Collision", "agent_grids", "collision_counts"]
