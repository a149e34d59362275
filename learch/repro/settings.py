"""The reproduction's sizes and every fixed choice: seeds, noise levels, settings, test sets.

Paper sections 3.3, 3.4 and 4.2. Every seed of a run derives from :data:`SEED`; the iteration
counts were fixed before any test scenario was run (see :mod:`learch.repro.experiments`).
"""

from __future__ import annotations

import dataclasses
from typing import Callable


@dataclasses.dataclass(frozen=True)
class Sizes:
    """How large a reproduction run is; every other choice is fixed in this module."""

    name: str
    simple_repeats: int
    """Demonstrations per start on ``simple-static`` (each with its own noise seed)."""
    dynamic_repeats: int
    """Demonstrations per start on ``simple-dynamic`` (Fig. 1)."""
    simple_iter: int
    gateway_iter: int
    gateway_repeats: int
    complex_extra_starts: int
    """Free cells of ``complex`` added to its listed starts as training starts."""
    complex_iter: int
    validation_starts: int
    """Training starts left out when choosing the goal feature
    (:func:`learch.repro.complex_world.select_features`)."""
    steps: tuple[int, ...]
    heldout_starts: int
    """Free cells of ``complex`` held out as test starts."""


QUICK = Sizes(
    name="quick", simple_repeats=1, dynamic_repeats=2, simple_iter=8, gateway_iter=8,
    gateway_repeats=1, complex_extra_starts=0, complex_iter=6, validation_starts=2,
    steps=(1, 5), heldout_starts=2,
)
FULL = Sizes(
    name="full", simple_repeats=1, dynamic_repeats=6, simple_iter=30, gateway_iter=30,
    gateway_repeats=2, complex_extra_starts=15, complex_iter=30, validation_starts=3,
    steps=(1, 2, 3, 4, 5), heldout_starts=8,
)

HUMAN_NOISE = 0.15
"""The demonstrator's noise standing in for a person's inconsistency (docs/design.md §4)."""
NOISE_LEVELS = (0.0, HUMAN_NOISE)
SEED = 0
"""Base seed of every demonstration, learner and sample in a run."""

SIMPLE_SETTINGS = (
    # (setting, feature set, refinement): paper 3.3, Fig. 2c-e.
    (1, "rays", "never"),
    (2, "rays+control", "never"),
    (3, "rays+control", "auto"),
)
FEATURE_SETS_FIG7 = ("window", "window+control", "window+control+goal")
GOAL_CANDIDATES = ("window+control+goal", "window+control+goal-geodesic")
"""The goal feature's distance, Manhattan (the paper's) or geodesic (BFS over the static map,
docs/design.md §2): chosen for the multi-step models by
:func:`learch.repro.complex_world.select_features`."""
GATEWAYS = (
    # (figure, scenario, demonstrator style): paper Figs. 4 and 5.
    (4, "gateway-yield", "smooth"),
    (5, "gateway-cut-in", "lining"),
)
TEST_SCENARIOS = (
    "complex-heldout-waypoints",
    "complex-heldout-agents",
    "smooth-turn",
    "trap",
)
FIGURES = (
    "fig1_refinement_need",
    "fig2_policies",
    "fig3_error_with_loss",
    "fig4_gateway_yield",
    "fig5_gateway_cut_in",
    "fig7_feature_sets",
    "fig8_smoothness",
    "fig10_steps",
    "fig11_trap",
)
"""Every figure: ``<name>.csv`` and ``<name>.png`` in a reproduction's output folder."""
HELDOUT = "complex (held-out starts)"
"""The test set of the free cells of ``complex`` that no demonstration starts from."""

Progress = Callable[[str], None]
"""Receives a short status line (stage and iteration) while an experiment runs."""


def quiet(_: str) -> None:
    """A :data:`Progress` that shows nothing."""
    return None
