"""Beyond the paper: safe and adaptive navigation on generated worlds (docs/design.md §7).

The paper leaves collision-free acting and an online choice of N open. This experiment
measures candidate learners on the three world families of :mod:`learch.repro.families`
(random blocks, narrow corridors with crossing traffic, traps), with the figures of
:mod:`learch.evaluation` and the avoidable collisions among them (those some valid command
would have escaped at their tick). Policies are named specs
(:class:`learch.policies.PolicySpec`, :mod:`learch.repro.beyond_policies`); worlds and starts come from
:mod:`learch.repro.beyond_worlds`, whose seeds keep training, validation and held-out apart.

* :func:`validation_candidates`: train each candidate on each *training* world (8 expert
  demonstrations, ``Demonstrator("smooth", noise=0.1)``, start ``i`` cycled over the world's
  starts, seed ``i``) and score it from *validation starts* of those worlds;
  :func:`validation_tables` also scores it on *validation waypoints*: waypoint variants of the
  training worlds drawn as the held-out waypoints are (:func:`waypoint_variant`), by seeds of
  their own (:data:`VALIDATION_VARIANT_SEED`), from the worlds' starts. The one place to
  choose a default.
* :func:`heldout_table`: the same training on each *held-out* world, tested from its own
  starts, from held-out starts, and with held-out waypoints; the demonstrator as reference.
  For reporting only.
* :func:`trap_verdict`: the paper's Fig. 11 claim (N = 5 is trapped less than N = 1: stuck,
  docs/design.md §5) in two data regimes, a few demonstrations of one traps world and many pooled
  from several, tested on the held-out traps worlds.
* :func:`markdown`: the tables for ``RESULTS.md``.

Every function takes plain settings (a :class:`BeyondSizes`, :data:`QUICK` or :data:`FULL`)
and returns rows of plain values; everything is seeded, so a rerun gives the same rows.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping, Sequence

from learch.core.scenario import Scenario
from learch.core.world import Position
from learch.evaluation.episodes import REPORTED, evaluate
from learch.policies import PAPER, PolicyKind, PolicySpec, build
from learch.repro.beyond_policies import ConfigError, as_spec, config_steps
from learch.repro.beyond_worlds import (
    FamilyWorld,
    heldout_worlds,
    training_worlds,
    validation_starts,
    waypoint_variant,
)
from learch.repro.families import FAMILIES
from learch.repro.settings import Progress, quiet

DEMO_NOISE = 0.1
"""The demonstrator's noise in every training set of this experiment."""
VALIDATION_SEED = 1
"""Draws the validation starts of the training worlds."""
HELDOUT_STARTS_SEED = 2
"""Draws the held-out starts of the held-out worlds."""
VARIANT_SEED = 3
"""Draws the held-out waypoints of the held-out worlds."""
VALIDATION_VARIANT_SEED = 4
"""Variant ``j`` of the validation waypoints of a training world is drawn by seed
``VALIDATION_VARIANT_SEED + j``."""
ALL = "all"
"""The ``family`` of a row pooled over every family."""
METRICS = tuple((metric.name, metric.field) for metric in REPORTED)
"""Row column and the :class:`learch.evaluation.Episode` field it is the per-episode mean of
(:data:`learch.evaluation.episodes.REPORTED`)."""
TESTS = ("starts", "held-out starts", "held-out waypoints")
"""The test sets of a held-out world (:func:`heldout_table`)."""
REGIMES = ("few", "pooled")
"""The data regimes of :func:`trap_verdict`."""
POLICIES: dict[str, str] = {
    "N=1": "learch:1",
    "N=5": "learch:5",
    "N=5 shield": "learch:5,shield",
    "N=5 shared cost": "learch:5,cost=shared",
    "adaptive": "adaptive:1/5,rule=low",
}
"""The held-out table's policies once the learner has the shield, the shared cost and the
adaptive policy (:func:`buildable` leaves out those the installed learner lacks)."""
REFERENCE = "demonstrator"
REFERENCE_SPEC = PolicySpec(PolicyKind.DEMONSTRATOR)


@dataclasses.dataclass(frozen=True)
class BeyondSizes:
    """How large a run of this experiment is; the seeds are fixed in this module."""

    name: str
    worlds: int
    """K: training worlds per family (seeds 0 .. K-1)."""
    heldout_worlds: int = 1
    """Generated held-out worlds per family (seeds 100 ..), besides the bundled one."""
    demos: int = 8
    """Expert demonstrations per world."""
    validation_starts: int = 4
    """Validation starts per training world."""
    validation_variants: int = 2
    """Validation waypoint variants per training world (each tested from the world's starts)."""
    heldout_starts: int = 4
    """Held-out starts per held-out world."""
    max_ticks: int | None = None
    """Episode length limit (``None``: the world's horizon)."""
    trap_few_demos: int = 3
    """Demonstrations of one traps world in the ``few`` regime."""
    trap_pooled_worlds: int = 4
    """Traps worlds pooled (``demos`` each) in the ``pooled`` regime."""
    families: tuple[str, ...] = FAMILIES


QUICK = BeyondSizes(name="quick", worlds=1, heldout_worlds=0, demos=4, validation_starts=2,
                    validation_variants=1, heldout_starts=2, max_ticks=120, trap_few_demos=2,
                    trap_pooled_worlds=2)
"""A smoke run: one training world per family, the bundled held-out worlds only, short
episodes (the validation of two 3-iteration candidates takes seconds)."""
FULL = BeyondSizes(name="full", worlds=2, heldout_worlds=1)
"""The reported run: two training and two held-out worlds per family, full horizons (with
today's N = 1 and N = 5 about five minutes on one core; five policies about twice that)."""


@dataclasses.dataclass(frozen=True)
class TrapVerdict:
    """Fig. 11's claim in one data regime: the rows and the verdict read from them."""

    regime: str
    rows: list[dict]
    holds: bool
    """N = 5 was stuck in fewer held-out traps episodes than N = 1."""
    verdict: str


# --------------------------------------------------------------------------------------------
# Training sets and rows


def expert_demos(scenario: Scenario, count: int, expert=None) -> list:
    """``count`` demonstrations: start ``i`` cycled over the world's starts, seed ``i``."""
    from learch.expert.demonstrator import Demonstrator

    expert = expert or Demonstrator(style="smooth", noise=DEMO_NOISE)
    return [expert.demonstrate(scenario, start=scenario.starts[i % len(scenario.starts)], seed=i)
            for i in range(count)]


def metric_row(episodes: Sequence, **keys: Any) -> dict:
    """``keys`` followed by the episode count and the per-episode means of :data:`METRICS`."""
    row = dict(keys)
    row["episodes"] = len(episodes)
    for column, field in METRICS:
        values = [float(getattr(e, field)) for e in episodes]
        row[column] = sum(values) / len(values) if values else math.nan
    return row


def _rows(episodes: dict[tuple, list], families: Sequence[str], key_names: Sequence[str],
          steps: Mapping[str, Any]) -> list[dict]:
    """Rows per (label, ..., family) and pooled over families, from episodes keyed so."""
    rows = []
    groups = list(dict.fromkeys(k[:-1] for k in episodes))
    for group in groups:
        pooled = []
        for family in families:
            runs = episodes.get((*group, family), [])
            pooled += runs
            if runs:
                rows.append(metric_row(runs, **dict(zip(key_names, group)),
                                       N=steps[group[0]], family=family))
        rows.append(metric_row(pooled, **dict(zip(key_names, group)), N=steps[group[0]],
                               family=ALL))
    return rows


Specs = Mapping[str, "PolicySpec | str"]
"""Named policies: specs or their labels."""


def _check(configs: Specs, reference: bool = False) -> dict[str, PolicySpec]:
    """``configs`` as specs (and the demonstrator last with ``reference``)."""
    if not configs:
        raise ValueError("give at least one named config")
    specs = {label: as_spec(config, label) for label, config in configs.items()}
    if reference:
        specs.setdefault(REFERENCE, REFERENCE_SPEC)
    return specs


def _steps(specs: Mapping[str, PolicySpec]) -> dict[str, Any]:
    return {label: config_steps(spec) for label, spec in specs.items()}


def buildable(configs: Specs) -> tuple[dict[str, PolicySpec], dict[str, str]]:
    """The specs the installed learner can build, and the others with the reason."""
    ok, skipped = {}, {}
    for label, config in configs.items():
        try:
            ok[label] = as_spec(config, label)
        except ConfigError as error:
            skipped[label] = str(error)
    return ok, skipped


# --------------------------------------------------------------------------------------------
# The experiments


def validation_candidates(configs: Specs, sizes: BeyondSizes = QUICK,
                          progress: Progress = quiet) -> list[dict]:
    """Each candidate trained on each training world, scored from its validation starts.

    Rows: ``candidate, N, family, episodes`` and the per-episode means of :data:`METRICS`,
    one per family and one pooled (``family = "all"``), candidates in the order given.
    """
    specs = _check(configs)
    episodes = _validation_episodes(specs, sizes, progress, variants=0)
    return _rows(episodes["starts"], sizes.families, ("candidate",), _steps(specs))


def validation_tables(configs: Specs, sizes: BeyondSizes = QUICK,
                      progress: Progress = quiet, reference: bool = True
                      ) -> tuple[list[dict], list[dict]]:
    """The rows of :func:`validation_candidates` and the same candidates' rows on validation
    waypoints (``sizes.validation_variants`` variants per training world, from its starts),
    each model trained once; with ``reference`` the demonstrator's rows come last in both."""
    specs = _check(configs, reference)
    episodes = _validation_episodes(specs, sizes, progress, sizes.validation_variants)
    return tuple(_rows(episodes[test], sizes.families, ("candidate",), _steps(specs))
                 for test in ("starts", "waypoints"))


def validation_variants(world: FamilyWorld, count: int) -> list[Scenario]:
    """The validation waypoint variants of a training world (seeds from
    :data:`VALIDATION_VARIANT_SEED`)."""
    return [waypoint_variant(world, VALIDATION_VARIANT_SEED + j) for j in range(count)]


def _validation_episodes(configs: Mapping[str, PolicySpec], sizes: BeyondSizes,
                         progress: Progress, variants: int) -> dict[str, dict[tuple, list]]:
    """Episodes keyed ``(label, family)`` per test (``starts``, ``waypoints``)."""
    episodes: dict[str, dict[tuple, list]] = {
        test: {(label, f): [] for label in configs for f in sizes.families}
        for test in ("starts", "waypoints")}
    for world in training_worlds(sizes.worlds, sizes.families):
        progress(f"validation: demonstrations on {world.name}")
        demos = expert_demos(world.scenario, sizes.demos)
        starts = validation_starts(world.scenario, sizes.validation_starts, VALIDATION_SEED)
        tests = [("starts", world.scenario, starts)]
        tests += [("waypoints", v, list(v.starts)) for v in validation_variants(world, variants)]
        for label, config in configs.items():
            progress(f"validation: {label} on {world.name}")
            policy = build(config, demos=demos)
            for test, scenario, test_starts in tests:
                summary = evaluate(policy, scenario, starts=test_starts,
                                   max_ticks=sizes.max_ticks)
                episodes[test][(label, world.family)] += summary.episodes
    return episodes


def heldout_tests(world: FamilyWorld, sizes: BeyondSizes
                  ) -> list[tuple[str, Scenario, list[Position]]]:
    """The three test sets of a held-out world: (test, scenario, starts), as in :data:`TESTS`."""
    scenario = world.scenario
    variant = waypoint_variant(world, VARIANT_SEED)
    return [
        ("starts", scenario, list(scenario.starts)),
        ("held-out starts", scenario,
         validation_starts(scenario, sizes.heldout_starts, HELDOUT_STARTS_SEED)),
        ("held-out waypoints", variant, list(variant.starts)),
    ]


def heldout_table(configs: Specs, sizes: BeyondSizes = QUICK,
                  progress: Progress = quiet, reference: bool = True) -> list[dict]:
    """Each policy trained on each held-out world's demonstrations, on its three test sets.

    Rows: ``policy, test, N, family, episodes`` and the means of :data:`METRICS`, per family and
    pooled; with ``reference`` the demonstrator (``policy = "demonstrator"``) comes last.
    """
    configs = _check(configs, reference)
    episodes: dict[tuple, list] = {(label, test, f): [] for label in configs for test in TESTS
                                   for f in sizes.families}
    for world in heldout_worlds(sizes.heldout_worlds, sizes.families):
        progress(f"held out: demonstrations on {world.name}")
        demos = expert_demos(world.scenario, sizes.demos)
        tests = heldout_tests(world, sizes)
        for label, config in configs.items():
            progress(f"held out: {label} on {world.name}")
            policy = build(config, demos=demos)
            for test, scenario, starts in tests:
                summary = evaluate(policy, scenario, starts=starts, max_ticks=sizes.max_ticks)
                episodes[(label, test, world.family)] += summary.episodes
    return _rows(episodes, sizes.families, ("policy", "test"), _steps(configs))


def trap_verdict(regime: str, sizes: BeyondSizes = QUICK,
                 learner: PolicySpec = PAPER, progress: Progress = quiet) -> TrapVerdict:
    """Fig. 11 (N = 5 is trapped less than N = 1) in one data ``regime``, on held-out traps.

    ``few``: ``sizes.trap_few_demos`` demonstrations of the first training traps world;
    ``pooled``: ``sizes.demos`` demonstrations of each of ``sizes.trap_pooled_worlds``
    training traps worlds, pooled into one model. ``learner`` is the LEARCH spec both models
    follow but for their N (default: the paper's method). Tested from the starts of every held-out traps world.
    """
    if regime not in REGIMES:
        raise ValueError(f"unknown regime {regime!r} (choose from {', '.join(REGIMES)})")
    if regime == "few":
        (world,) = training_worlds(1, ("traps",))
        demos = expert_demos(world.scenario, sizes.trap_few_demos)
        data = f"{len(demos)} demonstrations of {world.name}"
    else:
        worlds = training_worlds(sizes.trap_pooled_worlds, ("traps",))
        demos = [d for w in worlds for d in expert_demos(w.scenario, sizes.demos)]
        data = f"{sizes.demos} demonstrations from each of {len(worlds)} traps worlds, pooled"
    tests = heldout_worlds(sizes.heldout_worlds, ("traps",))
    rows = []
    for n in (1, 5):
        progress(f"traps ({regime}): N={n}")
        policy = build(dataclasses.replace(learner, n=n), demos=demos)
        runs = [e for world in tests
                for e in evaluate(policy, world.scenario, max_ticks=sizes.max_ticks).episodes]
        rows.append(metric_row(runs, regime=regime, policy=f"N={n}", N=n, worlds=len(tests)))
    return TrapVerdict(regime, rows, *_trap_words(regime, data, rows))


def _trap_words(regime: str, data: str, rows: Sequence[dict]) -> tuple[bool, str]:
    one, five = rows
    a, b = one["stuck_rate"], five["stuck_rate"]
    holds = b < a
    if holds:
        outcome = "holds"
    elif a == b == 0:
        outcome = "does not hold: neither N is trapped"
    elif a == b:
        outcome = "does not hold: N=5 is trapped as often as N=1"
    else:
        outcome = "does not hold: N=5 is trapped more often than N=1"
    verdict = (f"{regime} ({data}): on {five['episodes']} episodes of held-out traps worlds "
               f"N=5 is stuck in {b:.0%} (success {five['success_rate']:.0%}, "
               f"{five['collisions']:.2f} collisions), N=1 in {a:.0%} (success "
               f"{one['success_rate']:.0%}, {one['collisions']:.2f} collisions): "
               f"the claim {outcome}.")
    return holds, verdict


# --------------------------------------------------------------------------------------------
# Tables

_COLUMNS = tuple((metric.title, metric.name) for metric in REPORTED) + (("episodes", "episodes"),)


def table(rows: Sequence[Mapping[str, Any]], keys: Sequence[tuple[str, str]]) -> str:
    """A markdown table of ``rows``: the ``keys`` columns (title, key), then the metrics."""
    columns = [*keys, *_COLUMNS]

    def cell(value: Any) -> str:
        if value is None:
            return "-"
        if isinstance(value, float):
            return "-" if math.isnan(value) else f"{value:.2f}"
        return str(value)

    lines = ["| " + " | ".join(title for title, _ in columns) + " |",
             "|" + "|".join(" --- " for _ in columns) + "|"]
    lines += ["| " + " | ".join(cell(row.get(key)) for _, key in columns) + " |" for row in rows]
    return "\n".join(lines)


def markdown(validation: Sequence[dict] = (), heldout: Sequence[dict] = (),
             verdicts: Sequence[TrapVerdict] = (), sizes: BeyondSizes | None = None,
             validation_waypoints: Sequence[dict] = ()) -> str:
    """The "Beyond the paper" section of ``RESULTS.md`` from the rows of this module."""
    parts = ["## Beyond the paper: safe and adaptive navigation", ""]
    if sizes is not None:
        parts += [f"{sizes.name} sizes: {sizes.worlds} training and {sizes.heldout_worlds + 1} "
                  "held-out "
                  f"worlds per family ({', '.join(sizes.families)}), {sizes.demos} expert "
                  f"demonstrations per world (noise {DEMO_NOISE:g}). *Avoidable* collisions: "
                  "those some valid command would have escaped at their tick.", ""]
    if validation:
        parts += ["### Validation (training worlds, validation starts)", "",
                  table(validation, (("candidate", "candidate"), ("N", "N"),
                                     ("family", "family"))), ""]
    if validation_waypoints:
        parts += ["### Validation (training worlds, validation waypoints)", "",
                  table(validation_waypoints, (("candidate", "candidate"), ("N", "N"),
                                               ("family", "family"))), ""]
    if heldout:
        parts += ["### Held-out worlds", "",
                  table(heldout, (("policy", "policy"), ("N", "N"), ("test", "test"),
                                  ("family", "family"))), ""]
    if verdicts:
        parts += ["### Fig. 11 on held-out traps worlds", ""]
        parts += [table([r for v in verdicts for r in v.rows],
                        (("regime", "regime"), ("N", "N"), ("worlds", "worlds"))), ""]
        parts += [f"- {v.verdict}" for v in verdicts] + [""]
    return "\n".join(parts)


__all__ = [
    "ALL", "FULL", "METRICS", "POLICIES", "QUICK", "REFERENCE", "REGIMES", "TESTS",
    "BeyondSizes", "TrapVerdict", "buildable", "expert_demos", "heldout_table", "heldout_tests",
    "VALIDATION_VARIANT_SEED", "markdown", "metric_row", "table", "trap_verdict",
    "validation_candidates", "validation_tables", "validation_variants",
]
