"""Figs. 1-3: the 3x8 worlds, N = 1, 0-1 loss (paper 3.3).

Fig. 1 shows why the data set needs refinement (original LEARCH on ``simple-dynamic``);
Figs. 2 and 3 compare the paper's three settings on ``simple-static`` at each demonstrator
noise level of :data:`learch.repro.settings.NOISE_LEVELS`.
"""

from __future__ import annotations

from learch.core.scenario import load_scenario
from learch.core.world import initial_world
from learch.evaluation.episodes import rollout_policy
from learch.repro.records import Curves, SettingResult, SimpleResult, history_rows
from learch.repro.settings import (
    HUMAN_NOISE, NOISE_LEVELS, SIMPLE_SETTINGS, Progress, Sizes, quiet,
)
from learch.repro.training import demonstrate, fit, instances, unavoidable_mismatches


def fig1_refinement_need(sizes: Sizes, progress: Progress = quiet) -> Curves:
    """Fig. 1: classifier training error vs the policy's error with loss, original LEARCH.

    ``simple-dynamic``, ``rays+control``, N = 1, 0-1 loss, refinement never, demonstrations at
    the human-like noise level from every start.
    """
    scenario = load_scenario("simple-dynamic")
    demos = demonstrate(scenario, scenario.starts, noise=HUMAN_NOISE,
                        repeats=sizes.dynamic_repeats)
    learner = fit(demos, n_steps=1, feature_set="rays+control", n_iter=sizes.simple_iter,
                  refine="never", loss="zero_one", label="Fig. 1", progress=progress)
    return Curves(runs={"original LEARCH": history_rows(learner.history_)},
                  n_instances={"original LEARCH": instances(learner)})


def figs2_3_settings(sizes: Sizes, progress: Progress = quiet) -> tuple[SimpleResult, Curves]:
    """Figs. 2 and 3: settings 1-3 on ``simple-static`` at each noise level (paper 3.3)."""
    from learch.expert.demonstrator import Demonstrator

    scenario = load_scenario("simple-static")
    starts = [tuple(s) for s in scenario.starts]
    expert = Demonstrator(style="smooth", noise=0.0)
    demonstrator = {s: expert.act(initial_world(scenario, s)) for s in starts}
    settings = []
    runs: dict[str, list[dict]] = {}
    counts: dict[str, int] = {}
    for noise in NOISE_LEVELS:
        demos = demonstrate(scenario, starts, noise=noise, repeats=sizes.simple_repeats)
        for setting, feature_set, refine in SIMPLE_SETTINGS:
            label = f"setting {setting}, noise {noise:g}"
            learner = fit(demos, n_steps=1, feature_set=feature_set, n_iter=sizes.simple_iter,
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
    simple = SimpleResult(scenario=scenario, demonstrator=demonstrator, settings=settings)
    return simple, Curves(runs=runs, n_instances=counts)
