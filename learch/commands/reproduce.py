"""``learch-nav reproduce [--quick] --out DIR``: the paper's experiments, figures and verdicts.

Runs :func:`learch.repro.experiments.run_all` and writes into DIR a CSV and a PNG per figure and
``RESULTS.md`` (tables, images by relative link, one verdict per paper claim). Every file is
written atomically.
"""

from __future__ import annotations

import csv
import io
import os
import platform
import time
from pathlib import Path
from typing import Sequence

from learch.core.errors import UserError
from learch.core.fileio import write_atomic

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
"""Every figure: ``<name>.csv`` and ``<name>.png`` in the output folder."""


class OutputError(UserError):
    """The output folder cannot be used."""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "reproduce", help="regenerate the paper's experiments: figures, CSVs and RESULTS.md",
        description="Regenerate the paper's experiments (Figs. 1-5, 7, 8, 10, 11) with the "
                    "scripted demonstrator and fixed seeds; write a CSV and a PNG per figure "
                    "and RESULTS.md with a verdict per claim.",
    )
    parser.add_argument("--quick", action="store_true",
                        help="small sizes (a few minutes): fewer demonstrations and "
                             "iterations, N in {1, 5}")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def run(args) -> int:
    from learch.repro import experiments

    out = _output_folder(args.out)
    sizes = experiments.QUICK if args.quick else experiments.FULL
    began = time.perf_counter()
    with _progress(disabled=args.no_progress) as progress:
        results = experiments.run_all(sizes, progress)
    write_outputs(results, out, wall_seconds=time.perf_counter() - began)
    for claim in experiments.claims(results):
        print(f"{claim.figure:>12}  {claim.key:<22} {claim.verdict}")
    print(f"wrote {out / 'RESULTS.md'} and {len(FIGURES)} figures "
          f"in {time.perf_counter() - began:.0f} s")
    return 0


def _output_folder(text: str) -> Path:
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise OutputError(f"--out {text}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputError(f"--out {text}: cannot create folder: {error.strerror}") from None
    if not os.access(path, os.W_OK):
        raise OutputError(f"--out {text}: folder is not writable")
    return path


class _progress:
    """A tqdm bar whose description follows the experiments' status lines."""

    def __init__(self, disabled: bool):
        self.disabled = disabled

    def __enter__(self):
        from tqdm import tqdm

        self.bar = tqdm(total=None, unit="step", disable=self.disabled, dynamic_ncols=True,
                        bar_format="{desc} | {n_fmt} steps, {elapsed}")
        return self

    def __call__(self, status: str) -> None:
        self.bar.set_description_str(status, refresh=False)
        self.bar.update(1)

    def __exit__(self, *exc) -> None:
        self.bar.close()


# --------------------------------------------------------------------------------------------
# Writing


def _write_csv(path: Path, rows: Sequence[dict]) -> None:
    fields = list(dict.fromkeys(k for row in rows for k in row))
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _cell(v) for k, v in row.items()})
    write_atomic(path, buffer.getvalue().encode())


def _cell(value):
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, tuple):
        return " ".join(map(str, value))
    return value


def _curve_rows(runs: dict[str, list[dict]], key: str = "run") -> list[dict]:
    return [{key: label} | row for label, rows in runs.items() for row in rows]


def _frame_rows(worlds, policy: str) -> list[dict]:
    return [
        {
            "policy": policy,
            "tick": w.tick,
            "command": w.last_command or "",
            "robot_x": w.robot[0],
            "robot_y": w.robot[1],
            "collisions": w.collisions,
            "agents": " ".join(f"{a.position[0]},{a.position[1]}:{a.next_move}"
                               for a in w.agents),
        }
        for w in worlds
    ]


def write_outputs(results, out: Path, wall_seconds: float | None = None) -> None:
    """Every CSV and PNG of :data:`FIGURES` and ``RESULTS.md`` into ``out``."""
    from learch.repro import experiments as ex
    from learch.repro import figures as fg
    from learch.core.world import initial_world

    out = Path(out)
    # Fig. 1
    _write_csv(out / "fig1_refinement_need.csv", _curve_rows(results.fig1.runs))
    rows = results.fig1.runs["original LEARCH"]
    fg.plot_curves([("simple-dynamic, rays+control, N = 1, refinement never",
                     [("classifier training error", rows, "classifier_error"),
                      ("error of the learned policy with loss", rows, "error_with_loss")])],
                   out / "fig1_refinement_need.png", ylabel="training error",
                   title="Fig. 1: original LEARCH, classifier error vs policy error with loss")
    # Fig. 2
    simple = results.simple
    rows = [
        {"setting": "demonstrator", "noise": 0.0, "x": x, "y": y, "command": c}
        for (x, y), c in sorted(simple.demonstrator.items())
    ] + [
        {"setting": s.setting, "noise": s.noise, "x": x, "y": y, "command": c}
        for s in simple.settings for (x, y), c in sorted(s.policy.items())
    ]
    _write_csv(out / "fig2_policies.csv", rows)
    panels = [("demonstrator\n(Fig. 2b)", simple.demonstrator)] + [
        (f"setting {s.setting}, noise {s.noise:g}\n{s.mismatches}/{s.n_instances} mismatches",
         s.policy)
        for s in simple.settings
    ]
    fg.plot_policies(initial_world(simple.scenario, simple.scenario.starts[0]), panels,
                     out / "fig2_policies.png", reference=simple.demonstrator,
                     title="Fig. 2: learned command per cell on simple-static "
                           "(red: differs from the demonstrator)")
    # Fig. 3
    _write_csv(out / "fig3_error_with_loss.csv", _curve_rows(results.fig3.runs))
    from learch.repro.experiments import NOISE_LEVELS

    by = {(s.setting, s.noise): s for s in simple.settings}
    fg.plot_curves(
        [(f"{'consistent' if noise == 0 else 'noisy'} demonstrator (noise {noise:g})",
          [("original LEARCH (setting 2)", by[(2, noise)].history, "error_with_loss"),
           ("with data set refinement (setting 3)", by[(3, noise)].history, "error_with_loss")])
         for noise in NOISE_LEVELS],
        out / "fig3_error_with_loss.png", ylabel="training error with loss",
        colours=("#d62728", "black"),
        title="Fig. 3: error of the learned policy with loss on simple-static")
    # Figs. 4-5
    for g in results.gateways:
        name = f"fig{g.figure}_{g.scenario.name.replace('-', '_')}"
        demo_worlds = initial_world(g.scenario, g.start)
        from learch.core.world import rollout

        _write_csv(out / f"{name}.csv",
                   _frame_rows(g.worlds, "learned")
                   + _frame_rows(rollout(demo_worlds, g.demo_commands), f"demonstrator:{g.style}"))
        fg.plot_strip(g.worlds, out / f"{name}.png",
                      title=f"Fig. {g.figure}: learned policy on {g.scenario.name} "
                            f"(trained on {g.style} demonstrations), held-out start {g.start}: "
                            f"{'passes' if g.passed else 'does not pass'} the gate, "
                            f"{g.collisions} collisions")
    # Figs. 7 and 10
    for curves, name, title in (
        (results.fig7, "fig7_feature_sets", "Fig. 7: training error per feature set on complex"),
        (results.fig10, "fig10_steps", "Fig. 10: training error per step number N on complex"),
    ):
        _write_csv(out / f"{name}.csv", _curve_rows(curves.runs))
        fg.plot_curves([("complex, first command vs demonstration",
                         [(label, rows, "error_without_loss")
                          for label, rows in curves.runs.items()])],
                       out / f"{name}.png", title=title, ylabel="training error without loss")
    # Figs. 8 and 11
    behaviour = results.behaviour
    _write_csv(out / "fig8_smoothness.csv",
               [{k: r[k] for k in ("policy", "test", "episodes", "direction_changes", "moves",
                                   "turns_per_move",
                                   "success_rate", "ticks")} for r in behaviour.rows])
    _write_csv(out / "fig11_trap.csv",
               [{k: r[k] for k in ("policy", "test", "episodes", "stuck_rate", "collisions",
                                   "success_rate")} for r in behaviour.rows])
    _write_csv(out / "test_behaviour.csv", behaviour.rows)
    lo, hi = min(results.sizes.steps), max(results.sizes.steps)
    for name, focus, metrics, title in (
        ("fig8_smoothness", "smooth-turn", [("turns_per_move", "direction changes per move")],
         f"Fig. 8: smoothness on the test sets; rollouts on smooth-turn, N = {lo} vs N = {hi}"),
        ("fig11_trap", "trap", [("stuck_rate", "stuck episodes (rate)"),
                                ("collisions", "collisions / episode")],
         f"Fig. 11: trapping and collisions; rollouts on trap, N = {lo} vs N = {hi}"),
    ):
        episodes = [(f"N = {n}", behaviour.paths[(focus, f"LEARCH N={n}")]) for n in (lo, hi)]
        fg.plot_behaviour(behaviour.rows, metrics, episodes, out / f"{name}.png", title=title)
    write_atomic(out / "RESULTS.md",
                  results_markdown(results, ex.claims(results), wall_seconds).encode())


def _md_table(rows: Sequence[dict], columns: Sequence[tuple[str, str]]) -> str:
    lines = ["| " + " | ".join(label for _, label in columns) + " |",
             "|" + "|".join(" --- " for _ in columns) + "|"]
    for row in rows:
        cells = []
        for key, _ in columns:
            value = row.get(key, "")
            cells.append(f"{value:.3f}" if isinstance(value, float) else str(value))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def results_markdown(results, claims, wall_seconds: float | None = None) -> str:
    """The text of ``RESULTS.md``."""
    from learch.repro import experiments as ex

    sizes = results.sizes
    b = results.behaviour
    total = wall_seconds if wall_seconds is not None else results.seconds
    parts = [
        "# Reproduction of Yu & Wang (JISE 2014)",
        "",
        f"Generated by `learch-nav reproduce{' --quick' if sizes.name == 'quick' else ''}` "
        f"({sizes.name} sizes) in {total:.0f} s on {os.cpu_count()} cores "
        f"(Python {platform.python_version()}). The scripted demonstrator stands in for the "
        "paper's human subject; every seed is fixed, so a rerun gives the same numbers.",
        "",
        "## Claims",
        "",
    ]
    for claim in claims:
        parts.append(f"- **{claim.figure}, `{claim.key}`: {claim.verdict}.** "
                     f"Paper: {claim.paper}. Here: {claim.evidence}"
                     + (f" *Analysis:* {claim.analysis}" if claim.analysis else ""))
    parts += [
        "",
        "## Set-up",
        "",
        f"- Figs. 1-3: 3x8 worlds, N = 1, 0-1 loss, {sizes.simple_iter} iterations, "
        f"{sizes.simple_repeats} demonstration(s) per start; noise levels {ex.NOISE_LEVELS} "
        f"(the chance of a safe but different command at a tick).",
        f"- Figs. 4-5: {sizes.gateway_iter} iterations, N = 1, Manhattan loss, refinement "
        "`auto`; the test start is the scenario's first start, never demonstrated.",
        f"- Figs. 7, 8, 10, 11: `complex`, {sizes.complex_iter} iterations, refinement `auto`, "
        f"Manhattan loss, N in {list(sizes.steps)}, features `{results.selection.chosen}` "
        f"(chosen on training data, below; Fig. 7 compares "
        f"{', '.join(f'`{f}`' for f in results.fig7.runs)} at N = 1). Training: one "
        f"consistent demonstration from each of {len(b.train_starts)} starts "
        f"{_cells(b.train_starts)}. Tests, none of them demonstrated: the held-out starts "
        f"{_cells(b.test_starts)} of `complex`, and every listed start of "
        + ", ".join(f"`{t}`" for t in ex.TEST_SCENARIOS) + ".",
        "- Hyper-parameters: the learner's defaults (step size, stumps per round, refinement "
        "threshold 0.4); the iteration counts were fixed in advance. The goal feature's "
        "distance (the paper's Manhattan, or geodesic around walls) was chosen on training "
        f"data only: each candidate trained at N = 1 on the demonstrations from "
        f"{_cells(results.selection.fit_starts)} and rolled out from the training starts "
        f"{_cells(results.selection.validation_starts)} left out of that fit; most waypoints "
        f"reached wins. Nothing was tuned on a test start or test scenario.",
        "",
        _md_table(results.selection.rows, [
            ("feature_set", "candidate"), ("waypoints_reached", "validation waypoints reached"),
            ("waypoints_total", "of"), ("successes", "validation successes"),
            ("training_error", "training error without loss")]),
        "",
    ]
    parts += ["## Fig. 1: why refinement is needed", "",
              f"Original LEARCH on `simple-dynamic` ({results.fig1.n_instances['original LEARCH']}"
              f" instances; noisy demonstrator, noise {ex.HUMAN_NOISE:g}).", "",
              "![Fig. 1](fig1_refinement_need.png)", ""]
    parts += ["## Figs. 2 and 3: settings 1-3 on simple-static", "",
              "Setting 1: `rays`, original LEARCH; setting 2: `rays+control`, original "
              "LEARCH; setting 3: `rays+control` with data set refinement (`auto`). "
              "*Unavoidable*: demonstrated commands that contradict another demonstration in "
              "the same world state, a floor for any policy. Rollout success and stuck: the "
              "learned policy driven from every start.", "",
              "![Fig. 2](fig2_policies.png)", "",
              _md_table([
                  {"setting": s.setting, "features": s.feature_set, "refine": s.refine,
                   "noise": f"{s.noise:g}",
                   "mismatches": f"{s.mismatches} of {s.n_instances}",
                   "unavoidable": s.unavoidable,
                   "err": _final(s.history, "error_with_loss"),
                   "success": s.success_rate, "stuck": s.stuck_rate}
                  for s in results.simple.settings
              ], [("setting", "setting"), ("features", "features"), ("refine", "refinement"),
                  ("noise", "noise"), ("mismatches", "mismatches without loss"),
                  ("unavoidable", "unavoidable"),
                  ("err", "final error with loss"), ("success", "rollout success"),
                  ("stuck", "stuck")]),
              "", "![Fig. 3](fig3_error_with_loss.png)", ""]
    parts += ["## Figs. 4 and 5: the gateways", ""]
    for g in results.gateways:
        name = f"fig{g.figure}_{g.scenario.name.replace('-', '_')}"
        parts += [f"**Fig. {g.figure}, `{g.scenario.name}`** ({g.style} demonstrations from "
                  f"{_cells(g.train_starts)}; test start {g.start}): learned commands "
                  f"`{' '.join(g.commands)}`; demonstrator `{' '.join(g.demo_commands)}`.",
                  "", f"![Fig. {g.figure}]({name}.png)", ""]
    parts += ["## Fig. 7: feature sets", "", "![Fig. 7](fig7_feature_sets.png)", "",
              _final_table(results.fig7), "",
              "## Fig. 10: step number N", "", "![Fig. 10](fig10_steps.png)", "",
              _final_table(results.fig10), ""]
    parts += ["## Figs. 8 and 11: test behaviour", "",
              "Per-episode means on each test set (one episode per start; the agents are "
              "scripted, so every episode is deterministic). *Stuck*: no progress towards the "
              "active waypoint for 10 ticks at some point; *direction changes*: moves that "
              "differ from the previous move (stops skipped); *moves*: commands other than "
              "stop. A robot that stands still makes no direction changes, so the smoothness "
              "claim compares direction changes per move.", "",
              _md_table(b.rows, [("policy", "policy"), ("test", "test"),
                                 ("episodes", "episodes"), ("success_rate", "success"),
                                 ("collisions", "collisions"), ("stuck_rate", "stuck"),
                                 ("direction_changes", "direction changes"),
                                 ("moves", "moves"), ("ticks", "ticks")]),
              "", "![Fig. 8](fig8_smoothness.png)", "", "![Fig. 11](fig11_trap.png)", ""]
    parts += ["## Files", "",
              "Each figure's numbers are in the CSV of the same name; `test_behaviour.csv` "
              "holds the table above.", ""]
    return "\n".join(parts)


def _final(rows: list[dict], field: str) -> float:
    return float(rows[-1][field]) if rows else float("nan")


def _final_table(curves) -> str:
    rows = [
        {"run": label, "instances": curves.n_instances.get(label, ""),
         "without": _final(r, "error_without_loss"), "with": _final(r, "error_with_loss"),
         "classifier": _final(r, "classifier_error")}
        for label, r in curves.runs.items()
    ]
    return _md_table(rows, [("run", "run"), ("instances", "instances"),
                            ("without", "final error without loss"),
                            ("with", "final error with loss"),
                            ("classifier", "final classifier error")])


def _cells(cells) -> str:
    return ", ".join(f"({x}, {y})" for x, y in cells)
