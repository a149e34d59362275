"""The files of a reproduction run: a CSV and a PNG per figure, and ``RESULTS.md``.

:func:`write_outputs` writes every file of :data:`learch.repro.settings.FIGURES`,
``test_behaviour.csv`` and the page of :func:`learch.repro.report.results_markdown` into one
folder, each atomically (:func:`learch.core.fileio.write_atomic`). The CSVs hold the numbers
the figures draw.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Sequence

from learch.core.fileio import write_atomic
from learch.core.world import initial_world, rollout
from learch.repro import figures as fg
from learch.repro.claims import claims
from learch.repro.records import Curves, Results
from learch.repro.report import results_markdown
from learch.repro.settings import NOISE_LEVELS


def write_outputs(results: Results, out: Path) -> None:
    """Every CSV and PNG of the figures, ``test_behaviour.csv`` and ``RESULTS.md``."""
    out = Path(out)
    _fig1(results, out)
    _figs2_3(results, out)
    _gateways(results, out)
    _training_curves(results, out)
    _behaviour(results, out)
    write_atomic(out / "RESULTS.md", results_markdown(results, claims(results)).encode())


# --------------------------------------------------------------------------------------------
# CSV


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


# --------------------------------------------------------------------------------------------
# One writer per figure


def _fig1(results: Results, out: Path) -> None:
    _write_csv(out / "fig1_refinement_need.csv", _curve_rows(results.fig1.runs))
    rows = results.fig1.runs["original LEARCH"]
    fg.plot_curves([("simple-dynamic, rays+control, N = 1, refinement never",
                     [("classifier training error", rows, "classifier_error"),
                      ("error of the learned policy with loss", rows, "error_with_loss")])],
                   out / "fig1_refinement_need.png", ylabel="training error",
                   title="Fig. 1: original LEARCH, classifier error vs policy error with loss")


def _figs2_3(results: Results, out: Path) -> None:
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
    _write_csv(out / "fig3_error_with_loss.csv", _curve_rows(results.fig3.runs))
    by = {(s.setting, s.noise): s for s in simple.settings}
    fg.plot_curves(
        [(f"{'consistent' if noise == 0 else 'noisy'} demonstrator (noise {noise:g})",
          [("original LEARCH (setting 2)", by[(2, noise)].history, "error_with_loss"),
           ("with data set refinement (setting 3)", by[(3, noise)].history, "error_with_loss")])
         for noise in NOISE_LEVELS],
        out / "fig3_error_with_loss.png", ylabel="training error with loss",
        colours=("#d62728", "black"),
        title="Fig. 3: error of the learned policy with loss on simple-static")


def _gateways(results: Results, out: Path) -> None:
    for g in results.gateways:
        name = g.file_name
        demo_worlds = rollout(initial_world(g.scenario, g.start), g.demo_commands)
        _write_csv(out / f"{name}.csv",
                   _frame_rows(g.worlds, "learned")
                   + _frame_rows(demo_worlds, f"demonstrator:{g.style}"))
        fg.plot_strip(g.worlds, out / f"{name}.png",
                      title=f"Fig. {g.figure}: learned policy on {g.scenario.name} "
                            f"(trained on {g.style} demonstrations), held-out start {g.start}: "
                            f"{'passes' if g.passed else 'does not pass'} the gate, "
                            f"{g.collisions} collisions")


def _training_curves(results: Results, out: Path) -> None:
    figures: tuple[tuple[Curves, str, str], ...] = (
        (results.fig7, "fig7_feature_sets", "Fig. 7: training error per feature set on complex"),
        (results.fig10, "fig10_steps", "Fig. 10: training error per step number N on complex"),
    )
    for curves, name, title in figures:
        _write_csv(out / f"{name}.csv", _curve_rows(curves.runs))
        fg.plot_curves([("complex, first command vs demonstration",
                         [(label, rows, "error_without_loss")
                          for label, rows in curves.runs.items()])],
                       out / f"{name}.png", title=title, ylabel="training error without loss")


FIG8_COLUMNS = ("policy", "test", "episodes", "direction_changes", "moves", "turns_per_move",
                "success_rate", "ticks")
FIG11_COLUMNS = ("policy", "test", "episodes", "stuck_rate", "collisions", "success_rate")


def _behaviour(results: Results, out: Path) -> None:
    behaviour = results.behaviour
    _write_csv(out / "fig8_smoothness.csv",
               [{k: r[k] for k in FIG8_COLUMNS} for r in behaviour.rows])
    _write_csv(out / "fig11_trap.csv",
               [{k: r[k] for k in FIG11_COLUMNS} for r in behaviour.rows])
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
