"""Search over N-step command sequences under a log-costmap (docs/design.md §3; paper eq. 1, Alg. 1).

Candidates at a world are every command sequence of length ``N`` that is valid step by step
(after the last waypoint only ``stop`` is valid, so sequences pad with ``stop``). A sequence's
feature is the concatenation of phi for steps 1..N (length ``N * d``); its log-cost is
``S(F) = sum_t eta_t h_t(F)`` and its cost ``C = exp(S)``.

* Plain choice: ``argmin_a C(F(a))``. Loss-augmented choice: ``argmin_a C(F(a)) - l(a, demo)``.
* Ties go to the first sequence in lexicographic order over :data:`learch.core.world.COMMANDS`
  indices (``up < left < stop < right < down`` at every step).
* Loss ``manhattan`` (paper eq. 1): ``sum_n |p_n(a) - p_n(demo)|_1 / (2 * sum_{n=1..N} n)``,
  ``p_n`` the robot's cell after ``n`` steps. Loss ``zero_one``: 1 when the command sequences
  differ, 0 otherwise (for ``N = 1``: the first commands differ).

Two searches give the same answer, bit for bit:

* :func:`exhaustive_search`, the reference (the paper's way): simulate every sequence with
  :func:`learch.core.world.step` and featurise it with the reference :meth:`Featurizer.phi`.
* :func:`fast_search`: the model is a sum of decision stumps, each testing one dimension of one
  step, so ``S`` is a sum of per-step terms. :func:`learch.learn.graph.build_graph` builds once
  per world the layered DAG of distinct step states; edge scores come from the stumps, sequence
  scores from summing edge scores along the prefix tree (:func:`graph_log_costs`). A
  step-shared model (:attr:`learch.learn.model.LogCostmap.step_shared`, docs/design.md §7) has one
  step term for every depth: all edges are scored by one memoised scorer.

**The safety shield** (docs/design.md §7, ``safety="shield"``; :func:`choose`): among the candidates,
the minimum-cost one whose predicted steps hold no collision when one exists, otherwise the
minimum-cost one among those with the fewest collisions; ties again by the lexicographic order.
A candidate's collisions are those of its predicted worlds (``World.collisions`` increments of
its steps, 0 for the steps after the last waypoint: the episode is over there). ``"off"`` is the
paper's plain argmin. Both searches count them alike: the exhaustive one by simulating, the
fast one per edge of the graph (:mod:`learch.learn.collision`).

Both evaluate the model with the same arithmetic: per step, the stumps of that step folded in
model order (:meth:`learch.learn.model.LogCostmap.step_log_costs`), then the step terms added
in step order. Commands are :data:`learch.core.world.COMMANDS` indices
(:mod:`learch.learn.command_index`).
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from learch.core.world import COMMANDS, World, step, valid_commands
from learch.learn.command_index import INDEX, names
from learch.learn.features import Featurizer, PathFeatures
from learch.learn.graph import CandidateGraph, build_graph, prefix_sums
from learch.learn.model import LOSSES, LogCostmap


# --------------------------------------------------------------------------------------------
# Losses


def sequence_losses(commands: np.ndarray, positions: np.ndarray, demo: int, loss: str) -> np.ndarray:
    """``l(a, demo)`` for every candidate (paper eq. 1 for ``manhattan``).

    ``commands`` (P, N) COMMANDS indices, ``positions`` (P, N, 2) robot cells after each step,
    ``demo`` the row of the demonstrated sequence.
    """
    if loss == "manhattan":
        n_steps = positions.shape[1]
        distance = np.abs(positions.astype(np.int64) - positions[demo].astype(np.int64)).sum(axis=(1, 2))
        return distance / float(n_steps * (n_steps + 1))  # 2 * sum_{n=1..N} n
    if loss == "zero_one":
        return np.any(commands != commands[demo], axis=1).astype(np.float64)
    raise ValueError(f"unknown loss {loss!r} (choose from {', '.join(LOSSES)})")


SAFETIES = ("shield", "off")
"""How a policy treats predicted collisions when it acts (:func:`choose`)."""


def first_argmin(values: np.ndarray) -> int:
    """Index of the first minimum (the lexicographic tie-break)."""
    return int(np.flatnonzero(values == values.min())[0])


def fewest_collisions(collisions: np.ndarray) -> np.ndarray:
    """The rows the shield may choose from: those with the fewest collisions (none, if any can)."""
    return np.flatnonzero(collisions == collisions.min())


def choose(values: np.ndarray, collisions: np.ndarray | None, safety: str) -> int:
    """The row a policy picks: the first minimum of ``values``, among the fewest-collision rows
    under the shield (``safety="shield"``), among all of them with ``"off"``."""
    if safety == "off":
        return first_argmin(values)
    if safety != "shield":
        raise ValueError(f"unknown safety {safety!r} (choose from {', '.join(SAFETIES)})")
    rows = fewest_collisions(collisions)
    return int(rows[first_argmin(values[rows])])


# --------------------------------------------------------------------------------------------
# Results


@dataclasses.dataclass(frozen=True, eq=False)
class SearchResult:
    """Every candidate of one world with its cost; rows in lexicographic order."""

    commands: np.ndarray
    """int8 (P, N): COMMANDS indices of each candidate sequence."""
    positions: np.ndarray
    """(P, N, 2): the robot's cell after each step."""
    log_costs: np.ndarray
    """float64 (P,): S."""
    losses: np.ndarray | None
    """float64 (P,): l(a, demo) for a loss-augmented search, else None."""
    collisions: np.ndarray | None = None
    """int (P,): the collisions of each candidate's predicted steps (both searches fill it)."""

    @property
    def costs(self) -> np.ndarray:
        return np.exp(self.log_costs)

    @property
    def objective(self) -> np.ndarray:
        """``C - l`` (loss-augmented) or ``C``."""
        return self.costs if self.losses is None else self.costs - self.losses

    @property
    def best(self) -> int:
        return first_argmin(self.objective)

    def sequence(self, row: int) -> tuple[str, ...]:
        return names(self.commands[row])

    @property
    def best_sequence(self) -> tuple[str, ...]:
        return self.sequence(self.best)

    def choice(self, safety: str = "off") -> int:
        """The row of the objective's minimum under ``safety`` (:func:`choose`)."""
        return choose(self.objective, self.collisions, safety)

    def argmin_first_commands(self) -> set[str]:
        """First commands of every minimiser of the plain cost ``C`` (ties included)."""
        costs = self.costs
        return {COMMANDS[i] for i in np.unique(self.commands[costs == costs.min(), 0])}


def _demo_row(commands: np.ndarray, demo: Sequence[str]) -> int:
    target = np.array([INDEX[c] for c in demo], dtype=commands.dtype)
    rows = np.flatnonzero(np.all(commands == target, axis=1))
    if len(rows) == 0:
        raise ValueError(f"demonstrated sequence {tuple(demo)} is not a valid candidate")
    return int(rows[0])


# --------------------------------------------------------------------------------------------
# Exhaustive reference


@dataclasses.dataclass(frozen=True, eq=False)
class Candidates:
    """Every valid sequence from one world, simulated and featurised (the reference)."""

    commands: np.ndarray
    """int8 (P, N)."""
    positions: np.ndarray
    """int64 (P, N, 2)."""
    features: np.ndarray
    """float32 (P, N * d): the sequence features."""
    collisions: np.ndarray
    """int64 (P,): ``World.collisions`` increments along each sequence, steps from a done world
    left out."""


def enumerate_candidates(world: World, n_steps: int, featurizer: Featurizer) -> Candidates:
    """Simulate and featurise every valid N-step sequence from ``world`` (lexicographic)."""
    commands: list[list[int]] = []
    positions: list[list[tuple[int, int]]] = []
    features: list[np.ndarray] = []
    collisions: list[int] = []

    def grow(current: World, prefix: list[int], cells: list, feats: list, hits: int) -> None:
        if len(prefix) == n_steps:
            commands.append(list(prefix))
            positions.append(list(cells))
            features.append(np.concatenate(feats))
            collisions.append(hits)
            return
        for command in valid_commands(current):  # COMMANDS order
            after = step(current, command)
            new = 0 if current.done else after.collisions - current.collisions
            grow(after, prefix + [INDEX[command]], cells + [after.robot],
                 feats + [featurizer.phi(current, command, after)], hits + new)

    grow(world, [], [], [], 0)
    return Candidates(
        commands=np.asarray(commands, dtype=np.int8).reshape(-1, n_steps),
        positions=np.asarray(positions, dtype=np.int64).reshape(-1, n_steps, 2),
        features=np.asarray(features, dtype=np.float32).reshape(-1, n_steps * featurizer.dim),
        collisions=np.asarray(collisions, dtype=np.int64),
    )


def exhaustive_search(world: World, model: LogCostmap, featurizer: Featurizer,
                      demo: Sequence[str] | None = None, loss: str = "manhattan") -> SearchResult:
    """The reference search: every sequence simulated with ``step`` and scored on its full
    feature vector; ``demo`` (N commands) makes it loss-augmented."""
    candidates = enumerate_candidates(world, model.n_steps, featurizer)
    losses = None
    if demo is not None:
        row = _demo_row(candidates.commands, demo)
        losses = sequence_losses(candidates.commands, candidates.positions, row, loss)
    return SearchResult(
        commands=candidates.commands,
        positions=candidates.positions,
        log_costs=model.log_cost(candidates.features, featurizer.path_dims),
        losses=losses,
        collisions=candidates.collisions,
    )

# --------------------------------------------------------------------------------------------
# Fast exact search


def path_level_values(model: LogCostmap, path: PathFeatures, step_index: int) -> np.ndarray:
    """The path part of step ``step_index``'s term for each code of ``path``."""
    X = np.zeros((len(path.vectors), model.step_dim), dtype=np.float32)
    X[:, list(path.dims)] = path.vectors
    return model.step_log_cost_parts(X, step_index, path.dims)[1]


def graph_log_costs(graph: CandidateGraph, model: LogCostmap) -> np.ndarray:
    """``S`` of every candidate: edge terms per depth, summed along the prefix tree in step order."""
    if model.n_steps != graph.n_steps:
        raise ValueError(f"model has n_steps={model.n_steps}, graph {graph.n_steps}")
    if model.step_shared:
        return _shared_graph_log_costs(graph, model)
    # Each depth's edges by that step's memoised scorer: the values of
    # LogCostmap.step_log_costs (or of the first part of step_log_cost_parts), bit for bit.
    if graph.path_codes is None:
        edge = [model.step_scorer(n)(graph.features[n]) for n in range(graph.n_steps)]
        return prefix_sums(graph.parents, graph.edges, edge)
    dims = graph.path_dims
    edge = [model.step_scorer(n, dims)(graph.features[n]) for n in range(graph.n_steps)]
    level = [path_level_values(model, graph.path, n)[graph.path_codes[n]]
             for n in range(graph.n_steps)]
    return prefix_sums(graph.parents, graph.edges, edge, level)


def _shared_graph_log_costs(graph: CandidateGraph, model: LogCostmap) -> np.ndarray:
    """:func:`graph_log_costs` of a step-shared model: the step term is one function at every
    depth, so every depth's edges are scored at once by its memoised scorer
    (:class:`learch.learn.model.SharedStepScorer`, the same values bit for bit)."""
    dims = graph.path_dims if graph.path_codes is not None else ()
    values = model.shared_scorer(dims)(np.concatenate(graph.features))
    edge = np.split(values, np.cumsum([len(f) for f in graph.features])[:-1])
    if graph.path_codes is None:
        return prefix_sums(graph.parents, graph.edges, edge)
    path = path_level_values(model, graph.path, 0)  # the same at every step
    return prefix_sums(graph.parents, graph.edges, edge, [path[code] for code in graph.path_codes])


def search_graph(graph: CandidateGraph, model: LogCostmap, demo: Sequence[str] | None = None,
                 loss: str = "manhattan") -> SearchResult:
    """Score every path of ``graph``; ``demo`` makes it loss-augmented."""
    commands = graph.path_commands()
    positions = graph.path_positions()
    losses = None
    if demo is not None:
        losses = sequence_losses(commands, positions, _demo_row(commands, demo), loss)
    return SearchResult(commands=commands, positions=positions,
                        log_costs=graph_log_costs(graph, model), losses=losses,
                        collisions=graph.path_collisions())


def fast_search(world: World, model: LogCostmap, featurizer: Featurizer,
                demo: Sequence[str] | None = None, loss: str = "manhattan") -> SearchResult:
    """The fast exact search: same candidates, same costs as :func:`exhaustive_search`."""
    return search_graph(build_graph(world, model.n_steps, featurizer), model, demo, loss)


def best_first_command(world: World, model: LogCostmap, featurizer: Featurizer,
                       layer_cache: dict | None = None, safety: str = "off") -> str:
    """The receding-horizon command: first command of ``argmin_a C(F(a))`` (fast path), under
    the shield with ``safety="shield"`` (:func:`choose`)."""
    graph = build_graph(world, model.n_steps, featurizer, layer_cache)
    costs = np.exp(graph_log_costs(graph, model))
    row = choose(costs, graph.path_collisions() if safety == "shield" else None, safety)
    index = row
    for n in range(graph.n_steps - 1, 0, -1):
        index = graph.parents[n][index]
    return COMMANDS[int(graph.commands[0][graph.edges[0][index]])]
