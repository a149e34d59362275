"""Figs. 7 and 10: training on ``complex`` per feature set and per step number N (paper 3.5).

The multi-step models are trained on demonstrations of ``complex`` from its listed starts plus
a seeded sample of further free cells (:func:`learch.repro.training.split_complex_starts`);
the goal feature's distance is chosen on those training data only (:func:`select_features`).
"""

from __future__ import annotations

from typing import Sequence

from learch.core.scenario import Scenario, load_scenario
from learch.core.world import Position
from learch.evaluation.episodes import rollout_policy
from learch.repro.records import Curves, Selection, history_rows
from learch.repro.settings import FEATURE_SETS_FIG7, GOAL_CANDIDATES, Progress, Sizes, quiet
from learch.repro.training import demonstrate, fit, instances, split_complex_starts


def complex_training(sizes: Sizes, progress: Progress = quiet):
    """Demonstrations of ``complex`` from the training starts.

    Returns ``(scenario, demos, train_starts, test_starts)``; ``demos[i]`` starts at
    ``train_starts[i]``.
    """
    scenario = load_scenario("complex")
    train, test = split_complex_starts(scenario, sizes.complex_extra_starts, sizes.heldout_starts)
    progress(f"demonstrating complex from {len(train)} starts")
    demos = demonstrate(scenario, train, noise=0.0)
    return scenario, demos, train, test


def select_features(sizes: Sizes, scenario: Scenario, demos, train_starts: Sequence[Position],
                    progress: Progress = quiet) -> Selection:
    """Choose the goal feature on training data (see :class:`learch.repro.records.Selection`)."""
    k = sizes.validation_starts
    fit_demos, fit_starts = list(demos[:-k]), list(train_starts[:-k])
    validation = list(train_starts[-k:])
    rows = []
    for feature_set in GOAL_CANDIDATES:
        learner = fit(fit_demos, n_steps=1, feature_set=feature_set, n_iter=sizes.complex_iter,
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
                     validation_starts=validation)


def figs7_10_training(sizes: Sizes, demos, feature_set: str, progress: Progress = quiet):
    """Fig. 10 (N in ``sizes.steps`` with ``feature_set``) and Fig. 7 (feature sets at N = 1).

    Returns ``(fig7, fig10, models)``, ``models`` mapping N to the trained learner. Fig. 7
    holds the paper's three feature sets and ``feature_set`` if it is not one of them; a run
    Fig. 10 already made at N = 1 is reused.
    """
    models = {}
    runs10, counts10 = {}, {}
    for n in sizes.steps:
        learner = fit(demos, n_steps=n, feature_set=feature_set, n_iter=sizes.complex_iter,
                      refine="auto", loss="manhattan", label=f"Fig. 10 N={n}",
                      progress=progress)
        models[n] = learner
        runs10[f"N={n}"] = history_rows(learner.history_)
        counts10[f"N={n}"] = instances(learner)
    runs7, counts7 = {}, {}
    extra = (feature_set,) if feature_set not in FEATURE_SETS_FIG7 else ()
    for name in FEATURE_SETS_FIG7 + extra:
        if name == feature_set and 1 in models:
            runs7[name] = runs10["N=1"]
            counts7[name] = counts10["N=1"]
            continue
        learner = fit(demos, n_steps=1, feature_set=name, n_iter=sizes.complex_iter,
                      refine="auto", loss="manhattan", label=f"Fig. 7 {name}",
                      progress=progress)
        runs7[name] = history_rows(learner.history_)
        counts7[name] = instances(learner)
    return (Curves(runs=runs7, n_instances=counts7), Curves(runs=runs10, n_instances=counts10),
            models)
