"""The plain records the experiments return and the claims and the report read.

One record per figure or group of figures (paper Figs. 1-5, 7, 8, 10, 11); :class:`Results`
holds one run. Nothing here computes: the experiments fill the records
(:mod:`learch.repro.simple_worlds`, :mod:`learch.repro.gateways`,
:mod:`learch.repro.complex_world`, :mod:`learch.repro.behaviour`).
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

from learch.core.scenario import Scenario
from learch.core.world import Position, World
from learch.repro.settings import Sizes


def history_rows(history: Sequence) -> list[dict]:
    """A learner's ``history_`` (``IterationRecord`` list) as one dict per iteration."""
    return [{k: v for k, v in dataclasses.asdict(record).items()
             if isinstance(v, (int, float, bool, str))} for record in history]


@dataclasses.dataclass(frozen=True)
class Curves:
    """Per-iteration histories of several training runs (Figs. 1, 3, 7, 10)."""

    runs: dict[str, list[dict]]
    """Label -> one dict per iteration (``IterationRecord`` fields)."""
    n_instances: dict[str, int]


@dataclasses.dataclass(frozen=True)
class SettingResult:
    """One setting of paper 3.3 at one demonstrator noise level."""

    setting: int
    feature_set: str
    refine: str
    noise: float
    history: list[dict]
    mismatches: int
    """Mismatches without loss at the last iteration (paper: 1 of 142 vs 10 of 142)."""
    unavoidable: int
    """Mismatches no policy of the world can avoid
    (:func:`learch.repro.training.unavoidable_mismatches`)."""
    n_instances: int
    policy: dict[Position, str]
    """The learned command at tick 0 with the robot in each start cell (Fig. 2c-e)."""
    success_rate: float
    """Rollouts of the learned policy from every start that reach the goal."""
    stuck_rate: float


@dataclasses.dataclass(frozen=True)
class SimpleResult:
    """Figs. 2 and 3: the three settings on ``simple-static``."""

    scenario: Scenario
    demonstrator: dict[Position, str]
    """The consistent demonstrator's command per start cell (Fig. 2b)."""
    settings: list[SettingResult]


@dataclasses.dataclass(frozen=True)
class GatewayResult:
    """Figs. 4 and 5: the learned policy's rollout through a gate from a held-out start."""

    figure: int
    scenario: Scenario
    style: str
    start: Position
    train_starts: list[Position]
    worlds: list[World]
    commands: list[str]
    demo_commands: list[str]
    """The demonstrator's own commands from the same start (the style to reproduce)."""
    success: bool
    collisions: int
    demo_collisions: int

    @property
    def passed(self) -> bool:
        """Reached the waypoint beyond the gate without any collision."""
        return self.success and self.collisions == 0

    @property
    def file_name(self) -> str:
        """The figure's file name without suffix, e.g. ``fig4_gateway_yield``."""
        return f"fig{self.figure}_{self.scenario.name.replace('-', '_')}"


@dataclasses.dataclass(frozen=True)
class Selection:
    """The goal feature of the multi-step models, chosen on training demonstrations only.

    Each candidate of :data:`learch.repro.settings.GOAL_CANDIDATES` is trained at N = 1 on the
    demonstrations from ``fit_starts`` and rolled out from ``validation_starts`` (training
    starts left out of this fit); the one reaching most waypoints wins (ties: more successes,
    then lower training error). No test start or test scenario takes part.
    """

    chosen: str
    rows: list[dict]
    fit_starts: list[Position]
    validation_starts: list[Position]


@dataclasses.dataclass(frozen=True)
class LateFinish:
    """A failed episode's last world, where the model's best plan finishes later than it could.

    Finishing is reaching the last waypoint; a step is counted 1..N within the plan.
    """

    policy: str
    chosen_finish: int | None
    """The step at which the chosen plan finishes; ``None`` when it does not."""
    earliest_finish: int
    """The earliest step at which any candidate finishes."""
    chosen_log_cost: float
    earliest_log_cost: float
    """The log-cost of the cheapest candidate finishing at ``earliest_finish``."""


@dataclasses.dataclass(frozen=True)
class BehaviourResult:
    """Figs. 8 and 11 and the test-behaviour claims: policies on test starts and scenarios."""

    rows: list[dict]
    """One row per (policy, test set): success_rate, collisions, stuck_rate,
    direction_changes, moves, ticks, episodes (per-episode means), failed_near_goal and, for
    the planning policies, late_finish (counts)."""
    paths: dict[tuple[str, str], list[World]]
    """(scenario, policy) -> the worlds of one episode, for the figures."""
    train_starts: list[Position]
    test_starts: list[Position]
    late_finishes: list[LateFinish] = dataclasses.field(default_factory=list)
    """Every episode counted in a row's ``late_finish``."""
    done_log_costs: dict[str, tuple[float, ...]] = dataclasses.field(default_factory=dict)
    """LEARCH policy -> the log-cost of the constant feature vector of a finished step
    (docs/design.md §3) at each step 1..N of a plan."""


@dataclasses.dataclass(frozen=True)
class Results:
    """Every experiment of one reproduction run."""

    sizes: Sizes
    fig1: Curves
    simple: SimpleResult
    fig3: Curves
    gateways: list[GatewayResult]
    selection: Selection
    fig7: Curves
    fig10: Curves
    behaviour: BehaviourResult
    seconds: float
