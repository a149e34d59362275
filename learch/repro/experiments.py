"""The paper's experiments as functions returning plain data (paper sections 3.3, 3.4, 4.2).

Every experiment is deterministic: the scripted demonstrator (DESIGN §4) stands in for the
paper's human subject, and every seed is fixed here. :func:`run_all` runs them all at one of two
sizes (:data:`QUICK`, :data:`FULL`); :func:`claims` turns the results into one verdict per paper
claim. The ``reproduce`` command writes a CSV and a PNG per figure and ``RESULTS.md``.

Which data trains which test (paper 4.2: "for each testing scenario, either with different
waypoints or moving agents"): the multi-step models are trained on demonstrations of
``complex`` from its listed starts plus a seeded sample of further free cells, and are tested
on *other* free cells of ``complex`` (held-out starts), on ``complex-heldout-waypoints`` and
``complex-heldout-agents``, and on ``smooth-turn`` and ``trap``, none of which any training
demonstration visits. Hyper-parameters are the learner's defaults except the iteration counts
below, which were fixed before any test scenario was run (the training curves flatten by then);
nothing is tuned on a test scenario.
"""

from __future__ import annotations

import dataclasses
import math
import random
import time
from typing import Any, Callable, Sequence

from learch.evaluation.episodes import rollout_policy
from learch.core.scenario import Scenario, load_scenario
from learch.core.world import Position, World, initial_world

# --------------------------------------------------------------------------------------------
# Sizes and fixed choices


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
    """Training starts left out when choosing the goal feature (:func:`select_features`)."""
    steps: tuple[int, ...]
    heldout_starts: int
    """Free cells of ``complex`` held out as test starts."""


QUICK = Sizes(
    name="quick", simple_repeats=1, dynamic_repeats=2, simple_iter=8, gateway_iter=8, gateway_repeats=1,
    complex_extra_starts=0, complex_iter=6, validation_starts=2, steps=(1, 5),
    heldout_starts=2,
)
FULL = Sizes(
    name="full", simple_repeats=1, dynamic_repeats=6, simple_iter=30, gateway_iter=30, gateway_repeats=2,
    complex_extra_starts=15, complex_iter=30, validation_starts=3, steps=(1, 2, 3, 4, 5),
    heldout_starts=8,
)

HUMAN_NOISE = 0.15
"""The demonstrator's noise standing in for a person's inconsistency (DESIGN §4)."""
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
DESIGN §2): chosen for the multi-step models by :func:`select_features`."""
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
HELDOUT = "complex (held-out starts)"


# --------------------------------------------------------------------------------------------
# Plain data


def history_rows(history: Sequence[Any]) -> list[dict]:
    """A learner's ``history_`` as a list of dicts (one per iteration)."""
    rows = []
    for record in history:
        row = dataclasses.asdict(record) if dataclasses.is_dataclass(record) else dict(record)
        rows.append({k: v for k, v in row.items() if isinstance(v, (int, float, bool, str))})
    return rows


@dataclasses.dataclass(frozen=True)
class Curves:
    """Per-iteration histories of several training runs (Figs. 1, 3, 7, 10)."""

    figure: str
    runs: dict[str, list[dict]]
    """Label -> one dict per iteration (``IterationRecord`` fields)."""
    n_instances: dict[str, int]
    seconds: float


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
    """Mismatches no policy of the world can avoid (:func:`unavoidable_mismatches`)."""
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
    n_demos: int
    seconds: float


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
    n_instances: int
    seconds: float

    @property
    def passed(self) -> bool:
        """Reached the waypoint beyond the gate without any collision."""
        return self.success and self.collisions == 0


@dataclasses.dataclass(frozen=True)
class BehaviourResult:
    """Figs. 8 and 11 and the test-behaviour claims: policies on test starts and scenarios."""

    rows: list[dict]
    """One row per (policy, test set): success_rate, collisions, stuck_rate,
    direction_changes, ticks, episodes (per-episode means)."""
    paths: dict[tuple[str, str], list[World]]
    """(scenario, policy) -> the worlds of one episode, for the figures."""
    train_starts: list[Position]
    test_starts: list[Position]
    seconds: float


@dataclasses.dataclass(frozen=True)
class Results:
    sizes: Sizes
    fig1: Curves
    simple: SimpleResult
    fig3: Curves
    gateways: list[GatewayResult]
    selection: "Selection"
    fig7: Curves
    fig10: Curves
    behaviour: BehaviourResult
    seconds: float


Progress = Callable[[str], None]
"""Receives a short status line (stage and iteration) while an experiment runs."""


def _quiet(_: str) -> None:
    return None


# --------------------------------------------------------------------------------------------
# Helpers


def _demonstrate(scenario: Scenario, starts: Sequence[Position], *, style: str = "smooth",
                 noise: float = 0.0, repeats: int = 1, seed: int = SEED) -> list:
    """Demonstrations from each start, ``repeats`` times each, every one with its own seed."""
    from learch.expert.demonstrator import Demonstrator

    demonstrator = Demonstrator(style=style, noise=noise)
    demos = []
    for r in range(repeats):
        for i, start in enumerate(starts):
            demos.append(
                demonstrator.demonstrate(scenario, start=tuple(start), seed=seed + 1000 * r + i)
            )
    return demos


def _fit(demos, *, n_steps: int, feature_set: str, n_iter: int, refine: str, loss: str,
         label: str, progress: Progress):
    from learch.learn.learner import Learch

    learner = Learch(
        n_steps=n_steps, feature_set=feature_set, n_iter=n_iter, refine=refine, loss=loss,
        random_state=SEED,
    )

    def callback(record) -> None:
        progress(f"{label}: iteration {record.iteration}/{n_iter}")

    learner.fit(demos, callback=callback)
    return learner


def _instances(learner) -> int:
    history = getattr(learner, "history_", [])
    return int(history[-1].n_instances) if history else 0


def unavoidable_mismatches(demos) -> int:
    """Demonstrated commands that contradict another demonstration in the same world state.

    Worlds that agree on everything but the tick (robot, active waypoint, agents and their
    next moves) look the same to every feature set, so a policy gives them one command: in
    each such group at least the instances outside the most frequent command mismatch. A
    lower bound on the mismatches without loss of any learned policy (N = 1).
    """
    groups: dict[tuple, dict[str, int]] = {}
    for demo in demos:
        worlds = demo.worlds()
        for t in range(demo.instances_from, len(demo.commands)):
            if worlds[t].done:
                break
            key = worlds[t].key()[1:]
            counts = groups.setdefault(key, {})
            counts[demo.commands[t]] = counts.get(demo.commands[t], 0) + 1
    return sum(sum(c.values()) - max(c.values()) for c in groups.values())


def free_cells(scenario: Scenario, exclude: Sequence[Position] = ()) -> list[Position]:
    """Free cells that are not waypoints, agent starts or in ``exclude``, in row-major order."""
    taken = set(map(tuple, exclude)) | set(scenario.waypoints)
    taken |= {spec.start for spec in scenario.agents}
    return [
        (x, y)
        for y in range(scenario.height)
        for x in range(scenario.width)
        if scenario.is_free((x, y)) and (x, y) not in taken
    ]


def split_complex_starts(scenario: Scenario, n_extra: int, n_test: int,
                         seed: int = SEED) -> tuple[list[Position], list[Position]]:
    """Training starts (listed starts + ``n_extra`` sampled cells) and disjoint test starts."""
    listed = [tuple(s) for s in scenario.starts]
    pool = free_cells(scenario, exclude=listed)
    rng = random.Random(seed)
    rng.shuffle(pool)
    test = sorted(pool[:n_test])
    train = listed + sorted(pool[n_test:n_test + n_extra])
    return train, test


# --------------------------------------------------------------------------------------------
# Experiments


def fig1_refinement_need(sizes: Sizes, progress: Progress = _quiet) -> Curves:
    """Fig. 1: classifier training error vs the policy's error with loss, original LEARCH.

    ``simple-dynamic``, ``rays+control``, N = 1, 0-1 loss, refinement never, demonstrations at
    the human-like noise level from every start.
    """
    began = time.perf_counter()
    scenario = load_scenario("simple-dynamic")
    demos = _demonstrate(scenario, scenario.starts, noise=HUMAN_NOISE,
                         repeats=sizes.dynamic_repeats)
    learner = _fit(demos, n_steps=1, feature_set="rays+control", n_iter=sizes.simple_iter,
                   refine="never", loss="zero_one", label="Fig. 1", progress=progress)
    return Curves(
        figure="fig1", runs={"original LEARCH": history_rows(learner.history_)},
        n_instances={"original LEARCH": _instances(learner)},
        seconds=time.perf_counter() - began,
    )


def figs2_3_settings(sizes: Sizes, progress: Progress = _quiet) -> tuple[SimpleResult, Curves]:
    """Figs. 2 and 3: settings 1-3 on ``simple-static`` at each noise level (paper 3.3)."""
    from learch.expert.demonstrator import Demonstrator

    began = time.perf_counter()
    scenario = load_scenario("simple-static")
    starts = [tuple(s) for s in scenario.starts]
    expert = Demonstrator(style="smooth", noise=0.0)
    demonstrator = {s: expert.act(initial_world(scenario, s)) for s in starts}
    settings = []
    n_demos = 0
    runs: dict[str, list[dict]] = {}
    counts: dict[str, int] = {}
    for noise in NOISE_LEVELS:
        demos = _demonstrate(scenario, starts, noise=noise, repeats=sizes.simple_repeats)
        n_demos = len(demos)
        for setting, feature_set, refine in SIMPLE_SETTINGS:
            label = f"setting {setting}, noise {noise:g}"
            learner = _fit(demos, n_steps=1, feature_set=feature_set, n_iter=sizes.simple_iter,
                           refine=refine, loss="zero_one", label=f"Figs. 2-3 {label}",
                           progress=progress)
            history = history_rows(learner.history_)
            last = learner.history_[-1]
            episodes = [rollout_policy(learner, scenario, s) for s in starts]
            settings.append(SettingResult(
                setting=setting, feature_set=feature_set, refine=refine, noise=noise,
                history=history,
                mismatches=int(last.mismatches_without_loss),
                unavoidable=unavoidable_mismatches(demos),
                n_instances=int(last.n_instances),
                policy={s: learner.act(initial_world(scenario, s)) for s in starts},
                success_rate=sum(e.success for e in episodes) / len(episodes),
                stuck_rate=sum(e.stuck for e in episodes) / len(episodes),
            ))
            if setting in (2, 3):
                name = ("original LEARCH" if refine == "never" else "with data set refinement")
                runs[f"{name}, noise {noise:g}"] = history
                counts[f"{name}, noise {noise:g}"] = int(last.n_instances)
    seconds = time.perf_counter() - began
    simple = SimpleResult(scenario=scenario, demonstrator=demonstrator, settings=settings,
                          n_demos=n_demos, seconds=seconds)
    return simple, Curves(figure="fig3", runs=runs, n_instances=counts, seconds=seconds)


def figs4_5_gateways(sizes: Sizes, progress: Progress = _quiet) -> list[GatewayResult]:
    """Figs. 4 and 5: train on a gateway's demonstrations in one style, test from a held-out start.

    The test start is the scenario's default (first) start; the others are training starts.
    One-step greedy learner with the scenario's default feature set (paper 3.3).
    """
    from learch.expert.demonstrator import Demonstrator
    from learch.learn.features import default_feature_set

    results = []
    for figure, name, style in GATEWAYS:
        began = time.perf_counter()
        scenario = load_scenario(name)
        starts = [tuple(s) for s in scenario.starts]
        test, train = starts[0], starts[1:]
        demos = _demonstrate(scenario, train, style=style, noise=0.0, repeats=1)
        if sizes.gateway_repeats > 1:
            demos += _demonstrate(scenario, train, style=style, noise=HUMAN_NOISE / 2,
                                  repeats=sizes.gateway_repeats - 1, seed=SEED + 1)
        learner = _fit(demos, n_steps=1, feature_set=_feature_set_name(default_feature_set(scenario)),
                       n_iter=sizes.gateway_iter, refine="auto", loss="manhattan",
                       label=f"Fig. {figure} {name}", progress=progress)
        worlds = rollout_policy(learner, scenario, test).worlds()
        demo = Demonstrator(style=style, noise=0.0).demonstrate(scenario, start=test, seed=SEED)
        demo_worlds = demo.worlds()
        results.append(GatewayResult(
            figure=figure, scenario=scenario, style=style, start=test, train_starts=train,
            worlds=worlds, commands=[w.last_command for w in worlds[1:]],
            demo_commands=list(demo.commands), success=worlds[-1].done,
            collisions=worlds[-1].collisions, demo_collisions=demo_worlds[-1].collisions,
            n_instances=_instances(learner), seconds=time.perf_counter() - began,
        ))
    return results


def _feature_set_name(feature_set) -> str:
    return feature_set if isinstance(feature_set, str) else getattr(feature_set, "name")


@dataclasses.dataclass(frozen=True)
class Selection:
    """The goal feature of the multi-step models, chosen on training demonstrations only.

    Each candidate of :data:`GOAL_CANDIDATES` is trained at N = 1 on the demonstrations from
    ``fit_starts`` and rolled out from ``validation_starts`` (training starts left out of this
    fit); the one reaching most waypoints wins (ties: more successes, then lower training
    error). No test start or test scenario takes part.
    """

    chosen: str
    rows: list[dict]
    fit_starts: list[Position]
    validation_starts: list[Position]
    seconds: float


def complex_training(sizes: Sizes, progress: Progress = _quiet):
    """Demonstrations of ``complex`` from the training starts.

    Returns ``(scenario, demos, train_starts, test_starts)``; ``demos[i]`` starts at
    ``train_starts[i]``.
    """
    scenario = load_scenario("complex")
    train, test = split_complex_starts(scenario, sizes.complex_extra_starts, sizes.heldout_starts)
    progress(f"demonstrating complex from {len(train)} starts")
    demos = _demonstrate(scenario, train, noise=0.0)
    return scenario, demos, train, test


def select_features(sizes: Sizes, scenario: Scenario, demos, train_starts: Sequence[Position],
                    progress: Progress = _quiet) -> Selection:
    """Choose the goal feature on training data (see :class:`Selection`)."""
    began = time.perf_counter()
    k = sizes.validation_starts
    fit_demos, fit_starts = list(demos[:-k]), list(train_starts[:-k])
    validation = list(train_starts[-k:])
    rows = []
    for feature_set in GOAL_CANDIDATES:
        learner = _fit(fit_demos, n_steps=1, feature_set=feature_set, n_iter=sizes.complex_iter,
                       refine="auto", loss="manhattan", label=f"selection {feature_set}",
                       progress=progress)
        episodes = [rollout_policy(learner, scenario, start) for start in validation]
        rows.append({
            "feature_set": feature_set,
            "validation_episodes": len(episodes),
            "waypoints_reached": sum(e.waypoints_reached for e in episodes),
            "waypoints_total": len(episodes) * len(scenario.waypoints),
            "successes": sum(e.success for e in episodes),
            "training_error": float(learner.history_[-1].error_without_loss),
        })
    best = max(rows, key=lambda r: (r["waypoints_reached"], r["successes"],
                                    -r["training_error"]))
    return Selection(chosen=best["feature_set"], rows=rows, fit_starts=fit_starts,
                     validation_starts=validation, seconds=time.perf_counter() - began)


def figs7_10_training(sizes: Sizes, demos, feature_set: str, progress: Progress = _quiet):
    """Fig. 10 (N in ``sizes.steps`` with ``feature_set``) and Fig. 7 (feature sets at N = 1).

    Returns ``(fig7, fig10, models)``, ``models`` mapping N to the trained learner. Fig. 7
    holds the paper's three feature sets and ``feature_set`` if it is not one of them; a run
    Fig. 10 already made at N = 1 is reused.
    """
    began = time.perf_counter()
    models = {}
    runs10, counts10 = {}, {}
    for n in sizes.steps:
        learner = _fit(demos, n_steps=n, feature_set=feature_set, n_iter=sizes.complex_iter,
                       refine="auto", loss="manhattan", label=f"Fig. 10 N={n}",
                       progress=progress)
        models[n] = learner
        runs10[f"N={n}"] = history_rows(learner.history_)
        counts10[f"N={n}"] = _instances(learner)
    mid = time.perf_counter()
    runs7, counts7 = {}, {}
    for name in FEATURE_SETS_FIG7 + ((feature_set,) if feature_set not in FEATURE_SETS_FIG7
                                     else ()):
        if name == feature_set and 1 in models:
            runs7[name] = runs10["N=1"]
            counts7[name] = counts10["N=1"]
            continue
        learner = _fit(demos, n_steps=1, feature_set=name, n_iter=sizes.complex_iter,
                       refine="auto", loss="manhattan", label=f"Fig. 7 {name}",
                       progress=progress)
        runs7[name] = history_rows(learner.history_)
        counts7[name] = _instances(learner)
    end = time.perf_counter()
    fig7 = Curves(figure="fig7", runs=runs7, n_instances=counts7, seconds=end - mid)
    fig10 = Curves(figure="fig10", runs=runs10, n_instances=counts10, seconds=mid - began)
    return fig7, fig10, models


def test_behaviour(models: dict, demos, test_starts: Sequence[Position],
                   train_starts: Sequence[Position], feature_set: str,
                   progress: Progress = _quiet) -> BehaviourResult:
    """Figs. 8 and 11: every policy on every test set, against the demonstrator's own figures."""
    from learch.learn.baseline import BehaviourCloning
    from learch.expert.demonstrator import Demonstrator

    began = time.perf_counter()
    policies: dict[str, Any] = {f"LEARCH N={n}": m for n, m in sorted(models.items())}
    progress("fitting the behaviour-cloning baseline")
    policies["behaviour cloning"] = BehaviourCloning(feature_set).fit(demos)
    policies["demonstrator"] = Demonstrator(style="smooth", noise=0.0)
    tests: list[tuple[str, Scenario, list[Position]]] = [
        (HELDOUT, load_scenario("complex"), list(test_starts))
    ]
    for name in TEST_SCENARIOS:
        scenario = load_scenario(name)
        tests.append((name, scenario, [tuple(s) for s in scenario.starts]))
    rows = []
    paths: dict[tuple[str, str], list[World]] = {}
    for label, policy in policies.items():
        for test_name, scenario, starts in tests:
            progress(f"testing {label} on {test_name}")
            episodes = [rollout_policy(policy, scenario, start) for start in starts]
            row = _summary_row(label, test_name, episodes)
            if hasattr(policy, "plan"):
                row["late_finish"] = sum(
                    _prefers_late_finish(policy, e.worlds()[-1]) for e in episodes
                    if _failed_near_goal(e)
                )
            rows.append(row)
            paths[(test_name, label)] = episodes[0].worlds()
    return BehaviourResult(rows=rows, paths=paths, train_starts=list(train_starts),
                           test_starts=list(test_starts), seconds=time.perf_counter() - began)


test_behaviour.__test__ = False  # not a pytest test, despite the name


def _summary_row(policy: str, test: str, episodes: Sequence[Any]) -> dict:
    n = len(episodes)

    def mean(field: str) -> float:
        return sum(float(getattr(e, field)) for e in episodes) / n

    return {
        "policy": policy,
        "test": test,
        "episodes": n,
        "success_rate": mean("success"),
        "collisions": mean("collisions"),
        "stuck_rate": mean("stuck"),
        "direction_changes": mean("direction_changes"),
        "moves": sum(len(e.commands) - e.stops for e in episodes) / n,
        "ticks": mean("ticks"),
        "failed_near_goal": sum(_failed_near_goal(e) for e in episodes),
    } | {"turns_per_move": sum(e.direction_changes for e in episodes)
         / max(sum(len(e.commands) - e.stops for e in episodes), 1)}


def _prefers_late_finish(model, world: World) -> bool:
    """The model's best plan reaches the last waypoint later than another candidate could."""
    from learch.core.world import rollout

    def reach(sequence) -> int | None:
        for k, w in enumerate(rollout(world, sequence)):
            if w.done:
                return k
        return None

    plan = model.plan(world)
    times = [reach(seq) for seq, _ in plan.candidates]
    earliest = min((t for t in times if t is not None), default=None)
    best = reach(plan.commands)
    return earliest is not None and (best is None or best > earliest)


def _failed_near_goal(episode, radius: int = 2) -> bool:
    """Failed with only the last waypoint left and the robot within ``radius`` of it."""
    scenario = episode.scenario
    if episode.success or episode.waypoints_reached != len(scenario.waypoints) - 1:
        return False
    x, y = episode.worlds()[-1].robot
    gx, gy = scenario.waypoints[-1]
    return abs(x - gx) + abs(y - gy) <= radius


def run_all(sizes: Sizes, progress: Progress = _quiet) -> Results:
    """Every experiment at ``sizes``; deterministic."""
    began = time.perf_counter()
    progress("Fig. 1")
    fig1 = fig1_refinement_need(sizes, progress)
    progress("Figs. 2-3")
    simple, fig3 = figs2_3_settings(sizes, progress)
    progress("Figs. 4-5")
    gateways = figs4_5_gateways(sizes, progress)
    scenario, demos, train, test = complex_training(sizes, progress)
    selection = select_features(sizes, scenario, demos, train, progress)
    fig7, fig10, models = figs7_10_training(sizes, demos, selection.chosen, progress)
    behaviour = test_behaviour(models, demos, test, train, selection.chosen, progress)
    return Results(sizes=sizes, fig1=fig1, simple=simple, fig3=fig3, gateways=gateways,
                   selection=selection, fig7=fig7, fig10=fig10, behaviour=behaviour,
                   seconds=time.perf_counter() - began)


# --------------------------------------------------------------------------------------------
# Claims


REPRODUCED, PARTLY, NOT_REPRODUCED = "reproduced", "partly reproduced", "not reproduced"
VERDICTS = (REPRODUCED, PARTLY, NOT_REPRODUCED)
SIMILAR_RANGE = 0.05
"""Fig. 10's "similar" final training errors: within this absolute range of each other."""


@dataclasses.dataclass(frozen=True)
class Claim:
    """One claim of the paper and whether this run reproduces it."""

    key: str
    figure: str
    paper: str
    verdict: str
    evidence: str
    """One sentence with the numbers."""
    analysis: str = ""
    """Why it does not (fully) reproduce, from the numbers of the run; empty when it does."""


def _final(rows: list[dict], field: str) -> float:
    return float(rows[-1][field])


def _pooled(rows: Sequence[dict], policy: str, field: str, tests: Sequence[str] | None = None
            ) -> float:
    chosen = [r for r in rows if r["policy"] == policy and (tests is None or r["test"] in tests)]
    episodes = sum(r["episodes"] for r in chosen)
    return sum(r[field] * r["episodes"] for r in chosen) / max(episodes, 1)


def _grade(*checks: bool) -> str:
    if all(checks):
        return REPRODUCED
    return PARTLY if any(checks) else NOT_REPRODUCED


def claims(results: Results) -> list[Claim]:
    """One :class:`Claim` per paper claim, graded from the numbers of ``results``."""
    out = []
    # Fig. 1: the classifier's error climbs towards chance while the error with loss falls.
    rows = results.fig1.runs["original LEARCH"]
    first_loss, last_loss = float(rows[0]["error_with_loss"]), _final(rows, "error_with_loss")
    peak = max((float(r["classifier_error"]) for r in rows
                if not math.isnan(float(r["classifier_error"]))), default=math.nan)
    out.append(Claim(
        "why-refinement", "Fig. 1",
        "as the learned policy approaches the demonstrations its error with loss falls while "
        "the classifier's training error rises towards chance, so the data set needs refinement",
        _grade(last_loss <= first_loss, peak >= 0.4),
        f"on simple-dynamic the error with loss goes from {first_loss:.3f} to {last_loss:.3f} "
        f"while the classifier's training error peaks at {peak:.3f} (chance is 0.5).",
    ))
    # Figs. 2-3: refinement cuts mismatches without loss.
    by = {(s.setting, s.noise): s for s in results.simple.settings}
    parts, checks = [], []
    for noise in NOISE_LEVELS:
        s2, s3 = by[(2, noise)], by[(3, noise)]
        checks.append(s3.mismatches < s2.mismatches)
        kind = "consistent" if noise == 0 else f"noisy ({noise:g})"
        parts.append(
            f"{kind} demonstrator: {s3.mismatches} of {s3.n_instances} with refinement vs "
            f"{s2.mismatches} of {s2.n_instances} without ({s2.unavoidable} unavoidable)"
        )
    human = checks[NOISE_LEVELS.index(HUMAN_NOISE)]
    verdict = REPRODUCED if human and checks[0] else (PARTLY if any(checks) else NOT_REPRODUCED)
    if not any(checks) and all(by[(3, n)].mismatches == by[(2, n)].mismatches
                               for n in NOISE_LEVELS):
        parts.append("refinement left nothing to fix")
    avoidable = {n: by[(2, n)].mismatches - by[(2, n)].unavoidable for n in NOISE_LEVELS}
    analysis = ""
    if verdict != REPRODUCED:
        analysis = (
            "Without refinement the original LEARCH is already within "
            + " and ".join(f"{avoidable[n]} mismatches (noise {n:g})" for n in NOISE_LEVELS)
            + " of the floor set by demonstrations that contradict each other in the same "
            "world state (the smooth style depends on the previous move, which no feature "
            "shows, and noise adds more); refinement only drops pairs whose loss-augmented "
            "choice already is the demonstration, so it has little or nothing left to fix, "
            "and the last iteration's count moves by a few instances either way from one "
            "iteration to the next (see the CSV). The paper's 10 to 1 implies a first "
            "learner far above that floor."
        )
    out.append(Claim(
        "refinement", "Figs. 2-3",
        "data set refinement cuts the mismatches without loss (1 of 142 vs 10 of 142)",
        verdict, "; ".join(parts) + ".", analysis,
    ))
    # Fig. 2c: perception only learns stops that leave the agent stuck.
    s1, s2, s3 = (by[(k, HUMAN_NOISE)] for k in (1, 2, 3))
    stops = sum(c == "stop" for c in s1.policy.values())
    out.append(Claim(
        "perception-only-stuck", "Fig. 2c",
        "with perception features only the learned stop commands get the agent stuck, while "
        "adding control features lets it navigate",
        _grade(stops > 0 and s1.stuck_rate > 0,
               min(s2.success_rate, s3.success_rate) > s1.success_rate),
        f"setting 1 learns stop in {stops} of {len(s1.policy)} cells and reaches the goal from "
        f"{s1.success_rate:.0%} of the starts ({s1.stuck_rate:.0%} stuck); settings 2 and 3 "
        f"from {s2.success_rate:.0%} and {s3.success_rate:.0%}.",
    ))
    # Figs. 4-5: the gateway behaviours.
    for g in results.gateways:
        agree = sum(a == b for a, b in zip(g.commands, g.demo_commands))
        behaviour = ("bypasses the yielding agents" if g.figure == 4
                     else "cuts in behind a mid-line agent and follows it")
        def waits(commands: Sequence[str]) -> int:
            return next((i for i, c in enumerate(commands) if c != "stop"), len(commands))

        analysis = ""
        if not g.passed:
            analysis = "The learned policy does not get through the gate cleanly."
        elif agree < 0.8 * len(g.demo_commands):
            analysis = (f"It gets through safely but in its own way: the demonstrator waits "
                        f"{waits(g.demo_commands)} ticks and then goes through in one run "
                        f"({g.demo_commands.count('stop')} stops in all), the policy waits "
                        f"{waits(g.commands)} ticks and stops {g.commands.count('stop')} "
                        "times on the way, following the agent ahead; five training starts "
                        "teach the outcome but only part of the demonstrated timing.")
        out.append(Claim(
            g.scenario.name, f"Fig. {g.figure}",
            f"the learned policy {behaviour} and passes the gate without collision",
            _grade(g.passed, agree >= 0.8 * len(g.demo_commands)),
            f"from the held-out start {g.start} the policy "
            f"{'reaches' if g.success else 'does not reach'} the waypoint beyond the gate in "
            f"{len(g.commands)} ticks with {g.collisions} collisions (demonstrator: "
            f"{len(g.demo_commands)} ticks, {g.demo_collisions} collisions) and agrees with the "
            f"{g.style} demonstrator's commands on {agree} of {len(g.demo_commands)} ticks.",
            analysis,
        ))
    # Fig. 7: goal features cut the training error.
    finals = {k: _final(v, "error_without_loss") for k, v in results.fig7.runs.items()}
    goal, control, perception = (finals[k] for k in FEATURE_SETS_FIG7[::-1])
    verdict = _grade(goal < control, goal < perception, control <= perception)
    analysis = ""
    if verdict != REPRODUCED:
        tails = {k: [float(r["error_without_loss"]) for r in results.fig7.runs[k][-10:]]
                 for k in FEATURE_SETS_FIG7}
        analysis = (
            ("Goal features do give the lowest error; the order of the other two differs. "
             if goal < min(control, perception) else "")
            + "Over the last 10 iterations the means are "
            + ", ".join(f"{k} {sum(t) / len(t):.3f}" for k, t in tails.items())
            + ": without goal features neither set can tell which way the next waypoint "
            "lies, and both stay near the error of a policy that ignores it."
        )
    out.append(Claim(
        "goal-features", "Fig. 7",
        "goal features cut the training error (perception only highest, then perception + "
        "control, then with goal lowest)",
        verdict,
        f"final training error without loss on complex at N = 1: {perception:.3f} perception "
        f"only, {control:.3f} with control, {goal:.3f} with control and goal.", analysis,
    ))
    # Fig. 10: similar final errors across N, N = 1 a bit higher.
    finals = {k: _final(v, "error_without_loss") for k, v in results.fig10.runs.items()}
    spread = max(finals.values()) - min(finals.values())
    n1 = finals["N=1"]
    others = [v for k, v in finals.items() if k != "N=1"]
    verdict = _grade(spread <= SIMILAR_RANGE, bool(others) and n1 >= max(others))
    analysis = ""
    if verdict != REPRODUCED:
        tails = {k: [float(r["error_without_loss"]) for r in v[-10:]]
                 for k, v in results.fig10.runs.items()}
        highest = max(finals, key=finals.get)
        analysis = (
            ("The errors are similar, but " if spread <= SIMILAR_RANGE
             else "The errors differ by more than the tolerance and ")
            + f"{highest}, not N=1, ends highest. The final value is one draw from a curve "
            "that moves by a few hundredths per iteration; over the last 10 iterations the "
            "means and ranges are "
            + ", ".join(f"{k} {sum(t) / len(t):.3f} ({min(t):.3f}-{max(t):.3f})"
                        for k, t in tails.items())
            + ". The error counts the first command only, and a longer horizon does not make "
            "that command easier to fit for a consistent scripted demonstrator."
        )
    out.append(Claim(
        "steps-similar", "Fig. 10",
        "the final training errors are similar for every N, N = 1 a little higher",
        verdict,
        "final training errors " + ", ".join(f"{k} {v:.3f}" for k, v in finals.items())
        + f" (range {spread:.3f}; 'similar' means within {SIMILAR_RANGE}).", analysis,
    ))
    # Figs. 8 and 11: N = 5 turns less, gets trapped less, collides less than N = 1.
    rows = results.behaviour.rows
    n_lo, n_hi = f"LEARCH N={min(results.sizes.steps)}", f"LEARCH N={max(results.sizes.steps)}"
    for key, figure, field, what, focus in (
        ("turns-less", "Fig. 8", "turns_per_move", "changes direction less", "smooth-turn"),
        ("trapped-less", "Fig. 11", "stuck_rate", "gets trapped less", "trap"),
        ("collides-less", "Figs. 8, 11", "collisions", "collides less", None),
    ):
        def value(policy: str, tests: Sequence[str] | None = None) -> float:
            if field == "turns_per_move":  # a frozen robot is not a smooth one
                moves = _pooled(rows, policy, "moves", tests)
                return _pooled(rows, policy, "direction_changes", tests) / max(moves, 1e-9)
            return _pooled(rows, policy, field, tests)

        lo, hi, demo = value(n_lo), value(n_hi), value("demonstrator")
        checks = [hi < lo]
        unit = {"turns_per_move": "direction changes per move",
                "stuck_rate": "the share of stuck episodes",
                "collisions": "collisions per episode"}[field]
        sentence = (f"over all test episodes {unit} is {hi:.3f} at {n_hi[7:]} vs {lo:.3f} at "
                    f"{n_lo[7:]} (demonstrator {demo:.3f})")
        if focus:
            flo, fhi = value(n_lo, [focus]), value(n_hi, [focus])
            checks.append(fhi < flo)
            sentence += f"; on {focus} {fhi:.3f} vs {flo:.3f}"
        success = (f"; success rate {_pooled(rows, n_hi, 'success_rate'):.2f} at {n_hi[7:]} vs "
                   f"{_pooled(rows, n_lo, 'success_rate'):.2f} at {n_lo[7:]}")
        verdict = _grade(*checks)
        analysis = ""
        if verdict != REPRODUCED:
            failed = round(sum(r["episodes"] * (1 - r["success_rate"]) for r in rows
                               if r["policy"] == n_hi))
            near = sum(r["failed_near_goal"] for r in rows if r["policy"] == n_hi)
            total = sum(r["episodes"] for r in rows if r["policy"] == n_hi)
            analysis = (f"{n_hi[7:]} fails {failed:.0f} of {total} test episodes, {near} of them "
                        "within two cells of the last waypoint, moving back and forth beside "
                        "it (on smooth-turn and trap the last waypoint is the only one).")
            late = sum(r.get("late_finish", 0) for r in rows if r["policy"] == n_hi)
            if late:
                analysis += (
                    f" In {late} of these its final plan reaches the waypoint later than "
                    "another candidate could. A likely cause: a step after the "
                    "last waypoint is a stop, with the stop command's control features and "
                    "the surrounding window, and stops are what the demonstrations avoid, so "
                    "a 5-step plan that finishes at once pays for four such steps and one "
                    "that wanders and finishes at its last step pays for none (DESIGN §3's "
                    "done padding; the done step's features would need to be independent of "
                    "its surroundings and command)."
                )
            if failed == 0:
                analysis = f"{n_hi[7:]} succeeds in every test episode."
                if focus and not fhi < flo:
                    clo = _pooled(rows, n_lo, "collisions", [focus])
                    chi = _pooled(rows, n_hi, "collisions", [focus])
                    if key == "trapped-less":
                        analysis += (
                            f" On {focus} {n_lo[7:]} is not trapped either ({flo:.3f} vs "
                            f"{fhi:.3f}): with {clo:.1f} and {chi:.1f} collisions per "
                            "episode, both drive into the standing agent and on past it (the "
                            "paper's N = 5 behaviour of Fig. 11) instead of freezing in front "
                            "of it, so there is no freezing for N = 5 to avoid."
                        )
                    else:
                        analysis += (
                            f" {n_lo[7:]} is already about as smooth ({lo:.3f} against "
                            f"{hi:.3f} direction changes per move overall, {flo:.3f} against "
                            f"{fhi:.3f} on {focus}; the demonstrator {demo:.3f}): the N = 1 "
                            "policy shows little of the up-right-up-right jitter of paper 3.4 "
                            "here, so a longer horizon has little to remove."
                        )
        out.append(Claim(key, figure, f"N = 5 {what} than N = 1", verdict,
                         sentence + success + ".", analysis))
    return out
