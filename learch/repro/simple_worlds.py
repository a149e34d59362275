"""Figs. 1-3: the 3x8 worlds, N = 1, 0-1 loss (paper 3.3).

Fig. 1 shows why the data set needs refinement (original LEARCH on ``simple-dynamic``);
Figs. 2 and 3 compare the paper's three settings on ``simple-static`` at each demonstrator
noise level of :data:`learch.repro.settings.NOISE_LEVELS`.

Each training run is a unit of work returning plain data (``*_run``: lists, dicts, strings and
numbers, see :mod:`learch.repro.units`); the ``*_record``/``*_results`` functions turn those
into the records of :mod:`learch.repro.records`.
"""

from __future__ import annotations

from learch.core.scenario import load_scenario
from learch.core.world import initial_world
from learch.evaluation.episodes import rollout_policy
from learch.repro.records import Curves, SettingResult, SimpleResult, history_rows
from learch.repro.settings import (
    HUMAN_NOISE, NOISE_LEVELS, SIMPLE_SETTINGS, Progress, Sizes, quiet,
)
from learch.repro.training import bundled_demonstrations, fit, instances, unavoidable_mismatches


def fig1_run(sizes: Sizes, progress: Progress = quiet) -> dict:
    """Fig. 1's training run: ``{"history": [...], "n_instances": n}`` (see
    :func:`fig1_refinement_need`)."""
    scenario = load_scenario("simple-dynamic")
    demos = bundled_demonstrations("simple-dynamic", tuple(map(tuple, scenario.starts)),
                                   noise=HUMAN_NOISE, repeats=sizes.dynamic_repeats)
    learner = fit(demos, n_steps=1, feature_set="rays+control", n_iter=sizes.simple_iter,
                  refine="never", loss="zero_one", label="Fig. 1", progress=progress)
    return {"history": history_rows(learner.history_), "n_instances": instances(learner)}


def fig1_curves(run: dict) -> Curves:
    """The record of :func:`fig1_run`'s result."""
    return Curves(runs={"original LEARCH": run["history"]},
                  n_instances={"original LEARCH": run["n_instances"]})


def fig1_refinement_need(sizes: Sizes, progress: Progress = quiet) -> Curves:
    """Fig. 1: classifier training error vs the policy's error with loss, original LEARCH.

    ``simple-dynamic``, ``rays+control``, N = 1, 0-1 loss, refinement never, demonstrations at
    the human-like noise level from every start.
    """
    return fig1_curves(fig1_run(sizes, progress))


def demonstrator_commands() -> list[list]:
    """Fig. 2b: the consistent demonstrator's command per start cell of ``simple-static``, as
    ``[x, y, command]`` rows."""
    from learch.expert.demonstrator import Demonstrator

    scenario = load_scenario("simple-static")
    expert = Demonstrator(style="smooth", noise=0.0)
    return [[x, y, expert.act(initial_world(scenario, (x, y)))] for x, y in scenario.starts]


def setting_run(sizes: Sizes, noise: float, setting: int, progress: Progress = quiet) -> dict:
    """One setting of paper 3.3 at one noise level: the fields of
    :class:`learch.repro.records.SettingResult`, the policy as ``[x, y, command]`` rows."""
    feature_set, refine = {s: (f, r) for s, f, r in SIMPLE_SETTINGS}[setting]
    scenario = load_scenario("simple-static")
    starts = tuple(tuple(s) for s in scenario.starts)
    demos = bundled_demonstrations("simple-static", starts, noise=noise,
                                   repeats=sizes.simple_repeats)
    learner = fit(demos, n_steps=1, feature_set=feature_set, n_iter=sizes.simple_iter,
                  refine=refine, loss="zero_one",
                  label=f"Figs. 2-3 setting {setting}, noise {noise:g}", progress=progress)
    last = learner.history_[-1]
    episodes = [rollout_policy(learner, scenario, s) for s in starts]
    return {
        "setting": setting, "feature_set": feature_set, "refine": refine, "noise": noise,
        "history": history_rows(learner.history_),
        "mismatches": int(last.mismatches_without_loss),
        "unavoidable": unavoidable_mismatches(demos),
        "n_instances": int(last.n_instances),
        "policy": [[x, y, learner.act(initial_world(scenario, (x, y)))] for x, y in starts],
        "success_rate": sum(e.success for e in episodes) / len(episodes),
        "stuck_rate": sum(e.stuck for e in episodes) / len(episodes),
    }


def setting_record(run: dict) -> SettingResult:
    """The record of :func:`setting_run`'s result."""
    return SettingResult(**(run | {"policy": {(x, y): c for x, y, c in run["policy"]}}))


def simple_results(demonstrator: list[list],
                   runs: list[dict]) -> tuple[SimpleResult, Curves]:
    """Figs. 2 and 3 from :func:`demonstrator_commands` and the :func:`setting_run` results in
    the order of :data:`~learch.repro.settings.NOISE_LEVELS` x
    :data:`~learch.repro.settings.SIMPLE_SETTINGS`."""
    settings = [setting_record(run) for run in runs]
    runs3: dict[str, list[dict]] = {}
    counts: dict[str, int] = {}
    for s in settings:
        if s.setting in (2, 3):
            name = "original LEARCH" if s.refine == "never" else "with data set refinement"
            runs3[f"{name}, noise {s.noise:g}"] = s.history
            counts[f"{name}, noise {s.noise:g}"] = s.n_instances
    simple = SimpleResult(scenario=load_scenario("simple-static"),
                          demonstrator={(x, y): c for x, y, c in demonstrator},
                          settings=settings)
    return simple, Curves(runs=runs3, n_instances=counts)


def figs2_3_settings(sizes: Sizes, progress: Progress = quiet) -> tuple[SimpleResult, Curves]:
    """Figs. 2 and 3: settings 1-3 on ``simple-static`` at each noise level (paper 3.3)."""
    runs = [setting_run(sizes, noise, setting, progress)
            for noise in NOISE_LEVELS for setting, _, _ in SIMPLE_SETTINGS]
    return simple_results(demonstrator_commands(), runs)
