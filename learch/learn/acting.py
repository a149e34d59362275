"""Acting with a learned cost: the receding-horizon choice and the plan behind it (docs/design.md §3, §7).

A policy picks ``argmin_a C(F(a))`` over the candidate sequences, executes only the first
command and re-plans next tick; ties go to the lexicographically first sequence in
:data:`learch.core.world.COMMANDS` order. With ``safety="shield"`` it
picks among the candidates with the fewest predicted collisions — the collision-free ones when
there are any (:func:`learch.learn.search.choose`); ``"off"`` (the default) is the paper's plain argmin.
:class:`Plan` is what the choice saw, for the UI: every candidate with its cost and its
collisions, the sequence chosen and the one the plain argmin would have chosen.
"""

from __future__ import annotations

import dataclasses

from learch.learn.command_index import names
from learch.learn.search import SearchResult, choose, exhaustive_search, first_argmin


@dataclasses.dataclass(frozen=True)
class Plan:
    """The chosen sequence from one world, and every valid candidate's cost and collisions."""

    commands: tuple[str, ...]
    """The chosen sequence (the policy executes its first command)."""
    cost: float
    """``C = exp(S)`` of the chosen sequence."""
    log_cost: float
    candidates: tuple[tuple[tuple[str, ...], float], ...]
    """Every valid sequence with its cost, in lexicographic order."""
    collisions: tuple[int, ...] = ()
    """The predicted collisions of each candidate, in the order of ``candidates``."""
    safety: str = "off"
    """How the choice treated collisions: ``shield`` or ``off``."""
    chosen: int = 0
    """Index into ``candidates`` of the chosen sequence."""
    cheapest: int = 0
    """Index of the plain argmin (what ``safety="off"`` chooses)."""

    @property
    def shielded(self) -> bool:
        """The shield chose another sequence than the plain argmin."""
        return self.chosen != self.cheapest

    @property
    def first_command_costs(self) -> dict[str, float]:
        """The best cost of the sequences starting with each valid first command."""
        best: dict[str, float] = {}
        for sequence, cost in self.candidates:
            if sequence[0] not in best or cost < best[sequence[0]]:
                best[sequence[0]] = cost
        return best


def plan_from(result: SearchResult, safety: str) -> Plan:
    """The :class:`Plan` of a plain (no loss) search result under ``safety``."""
    costs = result.costs
    chosen = choose(costs, result.collisions, safety)
    sequences = [names(row) for row in result.commands.tolist()]
    return Plan(
        commands=sequences[chosen],
        cost=float(costs[chosen]),
        log_cost=float(result.log_costs[chosen]),
        candidates=tuple(zip(sequences, costs.tolist())),
        collisions=tuple(int(c) for c in result.collisions),
        safety=safety,
        chosen=chosen,
        cheapest=first_argmin(costs),
    )


def act_exhaustive(model, world, safety: str | None = None) -> str:
    """``model.act(world)`` by the exhaustive reference search (for benchmarks and tests);
    ``safety`` ``None`` is the model's own."""
    costmap, featurizer = model._costmap(world.scenario)
    result = exhaustive_search(world, costmap, featurizer)
    return result.sequence(result.choice(model.safety if safety is None else safety))[0]


__all__ = ["Plan", "act_exhaustive", "plan_from"]
