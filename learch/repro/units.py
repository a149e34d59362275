"""The reproduction as independent units of work, each a pure function of plain data.

A unit is named by a key, a tuple of strings and numbers, and :func:`run_unit` computes it from
the run's :func:`job_data` (the :class:`~learch.repro.settings.Sizes` as a dict) alone: it
rebuilds the scenarios by their bundled names and the demonstrations from the fixed seeds of
:mod:`learch.repro.settings`, trains and rolls out, and returns lists, dicts, strings and
numbers, never a model or a world. So the units can run in any order, in any process (see
:mod:`learch.parallel`), and :func:`assemble` builds the same
:class:`~learch.repro.records.Results` from them (scenarios loaded by name, worlds replayed
from the commands) whatever order they finished in.

The multi-step models need the goal feature set chosen first (paper 4.2,
:class:`~learch.repro.records.Selection`), so the units come in two groups:

1. :func:`first_keys`, which need no other unit: the goal-feature candidates (first, so the
   second group waits least), Fig. 7's feature sets, Fig. 1, Figs. 2-3 per (noise level,
   setting), Figs. 4-5 per gateway, and the demonstrator on the test sets;
2. :func:`second_keys`, added by :func:`next_keys` once both candidates are done: with the
   chosen feature set, LEARCH at each N (its Fig. 10 curve and its test behaviour, longest
   first) and the behaviour-cloning baseline.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

from learch.core.scenario import load_scenario
from learch.repro import behaviour as bh
from learch.repro import complex_world as cw
from learch.repro import gateways as gw
from learch.repro import simple_worlds as sw
from learch.repro.records import Results, history_rows
from learch.repro.settings import (
    FEATURE_SETS_FIG7, GATEWAYS, GOAL_CANDIDATES, NOISE_LEVELS, SIMPLE_SETTINGS, Sizes,
)
from learch.repro.training import instances

DATA_FORMAT = 1
"""The version of :func:`job_data`'s layout; a worker refuses another."""

Key = tuple
"""A unit's name: its kind, then its plain arguments (see :data:`UNITS`)."""


def job_data(sizes: Sizes) -> dict:
    """What every unit of a run at ``sizes`` shares: dicts, lists, strings and numbers."""
    data = dataclasses.asdict(sizes)
    return {"format": DATA_FORMAT, "sizes": data | {"steps": list(data["steps"])}}


def sizes_of(job: dict) -> Sizes:
    """The :class:`~learch.repro.settings.Sizes` of :func:`job_data`."""
    if job.get("format") != DATA_FORMAT:
        raise ValueError(f"reproduction data of format {job.get('format')!r}, expected "
                         f"{DATA_FORMAT} (install the same learch-nav on every worker)")
    return Sizes(**(job["sizes"] | {"steps": tuple(job["sizes"]["steps"])}))


def first_keys(sizes: Sizes) -> list[Key]:
    """The units that depend on no other, the selection's first."""
    return ([("selection", f) for f in GOAL_CANDIDATES]
            + [("curve", f) for f in FEATURE_SETS_FIG7]
            + [("fig1",), ("demonstrator",)]
            + [("setting", noise, s) for noise in NOISE_LEVELS for s, _, _ in SIMPLE_SETTINGS]
            + [("gateway", figure) for figure, _, _ in GATEWAYS]
            + [("fig2-demonstrator",)])


def second_keys(sizes: Sizes, chosen: str) -> list[Key]:
    """The units that need the chosen goal feature set, the longest (largest N) first."""
    keys: list[Key] = [("learch", chosen, n) for n in sorted(sizes.steps, reverse=True)]
    keys.append(("cloning", chosen))
    if chosen not in FEATURE_SETS_FIG7 and 1 not in sizes.steps:
        keys.append(("curve", chosen))
    return keys


def next_keys(sizes: Sizes, key: Key, results: dict[Key, Any]) -> list[Key]:
    """The units to add when the unit ``key`` is done (``results``: those done so far): the
    second group once the last selection unit is done, else none."""
    if key[0] == "selection" and all(("selection", f) in results for f in GOAL_CANDIDATES):
        return second_keys(sizes, chosen_feature_set(sizes, results))
    return []


def learch_unit(sizes: Sizes, feature_set: str, n: int) -> dict:
    """LEARCH at N = ``n``: its Fig. 10 curve, its test behaviour and its finished-step costs."""
    _, demos, _, test = cw.complex_training(sizes)
    learner = cw.curve_fit(sizes, demos, feature_set, n, f"Fig. 10 N={n}")
    return {"history": history_rows(learner.history_), "n_instances": instances(learner),
            "behaviour": bh.policy_behaviour(f"LEARCH N={n}", learner, test),
            "done_log_costs": list(bh.done_log_costs(learner, load_scenario("complex")))}


def cloning_unit(sizes: Sizes, feature_set: str) -> dict:
    """The behaviour-cloning baseline on ``feature_set``, trained on ``complex``, on the tests."""
    from learch.learn.baseline import BehaviourCloning

    _, demos, _, test = cw.complex_training(sizes)
    return bh.policy_behaviour("behaviour cloning", BehaviourCloning(feature_set).fit(demos),
                               test)


def demonstrator_unit(sizes: Sizes) -> dict:
    """The demonstrator itself on the tests (the reference of Figs. 8 and 11)."""
    from learch.expert.demonstrator import Demonstrator

    _, test = cw.complex_starts(sizes)
    return bh.policy_behaviour("demonstrator", Demonstrator(style="smooth", noise=0.0), test)


def fig2_unit(sizes: Sizes) -> list[list]:
    """Fig. 2b, the demonstrator's command per start (the same at every size)."""
    return sw.demonstrator_commands()


UNITS: dict[str, tuple[Callable[..., dict], Callable[..., str]]] = {
    "selection": (cw.candidate_run, lambda f: f"selection {f}"),
    "curve": (cw.curve_run, lambda f: f"Fig. 7 {f}"),
    "fig1": (sw.fig1_run, lambda: "Fig. 1"),
    "setting": (sw.setting_run, lambda noise, s: f"Figs. 2-3 setting {s}, noise {noise:g}"),
    "fig2-demonstrator": (fig2_unit, lambda: "Fig. 2b"),
    "gateway": (gw.gateway_run, lambda figure: f"Fig. {figure}"),
    "demonstrator": (demonstrator_unit, lambda: "the demonstrator on the test sets"),
    "learch": (learch_unit, lambda f, n: f"Fig. 10 N={n} and its tests"),
    "cloning": (cloning_unit, lambda f: "behaviour cloning on the test sets"),
}
"""Each kind of unit: the function of (sizes, *arguments) and its label for progress lines."""


def run_unit(job: dict, key: Key) -> Any:
    """The plain result of the unit ``key`` (a task for :class:`learch.parallel.Runner`)."""
    kind, *args = key
    return UNITS[kind][0](sizes_of(job), *args)


def unit_label(key: Key) -> str:
    """A short description of the unit ``key``."""
    kind, *args = key
    return UNITS[kind][1](*args)


def chosen_feature_set(sizes: Sizes, results: dict[Key, Any]) -> str:
    """The goal feature set the first batch's selection units choose."""
    train, _ = cw.complex_starts(sizes)
    return cw.selection_record(sizes, [results[("selection", f)] for f in GOAL_CANDIDATES],
                               train).chosen


def assemble(sizes: Sizes, results: dict[Key, Any], seconds: float) -> Results:
    """The :class:`~learch.repro.records.Results` of every unit's result, in the canonical
    order of the figures (never the order the units finished in)."""
    train, test = cw.complex_starts(sizes)
    selection = cw.selection_record(
        sizes, [results[("selection", f)] for f in GOAL_CANDIDATES], train)
    chosen = selection.chosen
    steps_runs = {n: results[("learch", chosen, n)] for n in sizes.steps}
    fig7, fig10 = cw.training_curves(sizes, chosen, steps_runs, {
        name: results[("curve", name)] for name in cw.fig7_names(chosen)
        if ("curve", name) in results})
    simple, fig3 = sw.simple_results(
        results[("fig2-demonstrator",)],
        [results[("setting", noise, s)] for noise in NOISE_LEVELS for s, _, _ in SIMPLE_SETTINGS])
    parts = [steps_runs[n]["behaviour"] for n in sorted(sizes.steps)]
    parts += [results[("cloning", chosen)], results[("demonstrator",)]]
    behaviour = bh.behaviour_record(parts, train, test, {
        f"LEARCH N={n}": steps_runs[n]["done_log_costs"] for n in sorted(sizes.steps)})
    return Results(
        sizes=sizes, fig1=sw.fig1_curves(results[("fig1",)]), simple=simple, fig3=fig3,
        gateways=[gw.gateway_record(results[("gateway", figure)]) for figure, _, _ in GATEWAYS],
        selection=selection, fig7=fig7, fig10=fig10, behaviour=behaviour, seconds=seconds,
    )

