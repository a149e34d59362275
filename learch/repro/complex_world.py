"""Figs. 7 and 10: training on ``complex`` per feature set and per step number N (paper 3.5).

The multi-step models are trained on demonstrations of ``complex`` from its listed starts plus
a seeded sample of further free cells (:func:`learch.repro.training.split_complex_starts`);
the goal feature's distance is chosen on those training data only (:func:`select_features`).
Each training run is a unit of work returning plain data (:func:`candidate_run`,
:func:`curve_run`, see :mod:`learch.repro.units`).
"""

from __future__ import annotations

from typing import Sequence

from learch.core.scenario import Scenario, load_scenario
from learch.core.world import Position
from learch.evaluation.episodes import rollout_policy
from learch.repro.records import Curves, Selection, history_rows
from learch.repro.settings import FEATURE_SETS_FIG7, GOAL_CANDIDATES, Progress, Sizes, quiet
from learch.repro.training import bundled_demonstrations, fit, instances, split_complex_starts


def complex_starts(sizes: Sizes) -> tuple[list[Position], list[Position]]:
    """The training and the held-out test starts of ``complex`` at ``sizes``."""
    return split_complex_starts(load_scenario("complex"), sizes.complex_extra_starts,
                                sizes.heldout_starts)


def complex_training(sizes: Sizes, progress: Progress = quiet):
    """Demonstrations of ``complex`` from the training starts.

    Returns ``(scenario, demos, train_starts, test_starts)``; ``demos[i]`` starts at
    ``train_starts[i]``.
    """
    scenario = load_scenario("complex")
    train, test = complex_starts(sizes)
    progress(f"demonstrating complex from {len(train)} starts")
    demos = list(bundled_demonstrations("complex", tuple(train), noise=0.0))
    return scenario, demos, train, test


def candidate_row(sizes: Sizes, feature_set: str, scenario: Scenario, demos,
                  train_starts: Sequence[Position], progress: Progress = quiet) -> dict:
    """One goal-feature candidate trained at N = 1 without the validation starts and rolled
    out from them: a row of :attr:`learch.repro.records.Selection.rows`."""
    k = sizes.validation_starts
    learner = fit(list(demos[:-k]), n_steps=1, feature_set=feature_set,
                  n_iter=sizes.complex_iter, refine="auto", loss="manhattan",
                  label=f"selection {feature_set}", progress=progress)
    episodes = [rollout_policy(learner, scenario, start) for start in train_starts[-k:]]
    return {
        "feature_set": feature_set,
        "validation_episodes": len(episodes),
        "waypoints_reached": sum(e.waypoints_reached for e in episodes),
        "waypoints_total": len(episodes) * len(scenario.waypoints),
        "successes": sum(e.success for e in episodes),
        "training_error": float(learner.history_[-1].error_without_loss),
    }


def candidate_run(sizes: Sizes, feature_set: str, progress: Progress = quiet) -> dict:
    """:func:`candidate_row` on the demonstrations of :func:`complex_training`."""
    scenario, demos, train, _ = complex_training(sizes)
    return candidate_row(sizes, feature_set, scenario, demos, train, progress)


def selection_record(sizes: Sizes, rows: Sequence[dict],
                     train_starts: Sequence[Position]) -> Selection:
    """The candidate reaching most waypoints wins (ties: more successes, then lower training
    error); ``rows`` in the order of :data:`~learch.repro.settings.GOAL_CANDIDATES`."""
    k = sizes.validation_starts
    best = max(rows, key=lambda r: (r["waypoints_reached"], r["successes"],
                                    -r["training_error"]))
    return Selection(chosen=best["feature_set"], rows=list(rows),
                     fit_starts=list(train_starts[:-k]),
                     validation_starts=list(train_starts[-k:]))


def select_features(sizes: Sizes, scenario: Scenario, demos, train_starts: Sequence[Position],
                    progress: Progress = quiet) -> Selection:
    """Choose the goal feature on training data (see :class:`learch.repro.records.Selection`)."""
    rows = [candidate_row(sizes, feature_set, scenario, demos, train_starts, progress)
            for feature_set in GOAL_CANDIDATES]
    return selection_record(sizes, rows, train_starts)


def curve_fit(sizes: Sizes, demos, feature_set: str, n_steps: int, label: str,
              progress: Progress = quiet):
    """One training run on ``complex`` (Figs. 7 and 10): the learner."""
    return fit(demos, n_steps=n_steps, feature_set=feature_set, n_iter=sizes.complex_iter,
               refine="auto", loss="manhattan", label=label, progress=progress)


def curve_run(sizes: Sizes, feature_set: str, progress: Progress = quiet) -> dict:
    """Fig. 7's run of one feature set at N = 1: ``{"history": [...], "n_instances": n}``."""
    _, demos, _, _ = complex_training(sizes)
    learner = curve_fit(sizes, demos, feature_set, 1, f"Fig. 7 {feature_set}", progress)
    return {"history": history_rows(learner.history_), "n_instances": instances(learner)}


def fig7_names(feature_set: str) -> tuple[str, ...]:
    """Fig. 7's feature sets: the paper's three and the chosen ``feature_set`` if another."""
    return FEATURE_SETS_FIG7 + ((feature_set,) if feature_set not in FEATURE_SETS_FIG7 else ())


def training_curves(sizes: Sizes, feature_set: str, steps_runs: dict[int, dict],
                    fig7_runs: dict[str, dict]) -> tuple[Curves, Curves]:
    """Figs. 7 and 10 from the runs per N (``feature_set``) and per feature set (N = 1).

    A Fig. 7 run of ``feature_set`` is the Fig. 10 run at N = 1 when there is one."""
    runs10 = {f"N={n}": steps_runs[n]["history"] for n in sizes.steps}
    counts10 = {f"N={n}": steps_runs[n]["n_instances"] for n in sizes.steps}
    runs7, counts7 = {}, {}
    for name in fig7_names(feature_set):
        run = steps_runs[1] if name == feature_set and 1 in steps_runs else fig7_runs[name]
        runs7[name], counts7[name] = run["history"], run["n_instances"]
    return (Curves(runs=runs7, n_instances=counts7), Curves(runs=runs10, n_instances=counts10))


def figs7_10_training(sizes: Sizes, demos, feature_set: str, progress: Progress = quiet):
    """Fig. 10 (N in ``sizes.steps`` with ``feature_set``) and Fig. 7 (feature sets at N = 1).

    Returns ``(fig7, fig10, models)``, ``models`` mapping N to the trained learner. Fig. 7
    holds the paper's three feature sets and ``feature_set`` if it is not one of them; a run
    Fig. 10 already made at N = 1 is reused.
    """
    models, steps_runs, fig7_runs = {}, {}, {}
    for n in sizes.steps:
        models[n] = curve_fit(sizes, demos, feature_set, n, f"Fig. 10 N={n}", progress)
        steps_runs[n] = {"history": history_rows(models[n].history_),
                         "n_instances": instances(models[n])}
    for name in fig7_names(feature_set):
        if name == feature_set and 1 in models:
            continue
        learner = curve_fit(sizes, demos, name, 1, f"Fig. 7 {name}", progress)
        fig7_runs[name] = {"history": history_rows(learner.history_),
                           "n_instances": instances(learner)}
    fig7, fig10 = training_curves(sizes, feature_set, steps_runs, fig7_runs)
    return fig7, fig10, models
