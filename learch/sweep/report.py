"""A sweep's files: results.csv (one row per seed, option set, N and test scenario) and
summary.md (means over the seeds with their range), both written atomically.

Rows are sorted canonically, never in the order cells finished: by seed, option set (the
spec's order), N, test scenario (the spec's order). Floats are written with Python's shortest
round-trip form (``repr``), so two runs agree on results.csv exactly when they agree bit for
bit.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from learch.core.fileio import write_atomic
from learch.sweep.cell import COLUMNS, METRICS
from learch.sweep.spec import SweepSpec

RESULTS_FILE = "results.csv"
SUMMARY_FILE = "summary.md"


def sorted_rows(spec: SweepSpec, results: Mapping[tuple, Sequence[dict]]) -> list[dict]:
    """Every cell's rows in the canonical order (module docstring)."""
    option_rank = {name: i for i, name in enumerate(spec.options)}
    test_rank = {ref.label: i for i, ref in enumerate(spec.test)}
    rows = [row for cell in spec.cells() for row in results[cell]]
    return sorted(rows, key=lambda r: (r["seed"], option_rank[r["options"]], r["N"],
                                       test_rank[r["test"]]))


def _value(value) -> str:
    if isinstance(value, float):
        return repr(value)
    return str(value)


def results_csv(rows: Iterable[dict]) -> str:
    """The text of results.csv: a header of :data:`learch.sweep.cell.COLUMNS`, then the rows."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    for row in rows:
        writer.writerow([_value(row[column]) for column in COLUMNS])
    return buffer.getvalue()


def _spread(values: Sequence[float]) -> str:
    """``mean [min, max]`` over the seeds."""
    finite = [v for v in values if not math.isnan(v)]
    if not finite:
        return "-"
    mean = math.fsum(finite) / len(finite)
    return f"{mean:.2f} [{min(finite):.2f}, {max(finite):.2f}]"


def _options_text(params: dict) -> str:
    if not params:
        return "the learner's defaults"
    return ", ".join(f"`{k}={v}`" for k, v in params.items())


def summary_md(spec: SweepSpec, rows: Sequence[dict]) -> str:
    """The text of summary.md: what was run, then one table line per option set, N and test
    scenario with each metric's mean over the seeds and its range."""
    name = Path(spec.source).name
    expert = f"{spec.expert_style}" + (f", noise {spec.expert_noise:g}" if spec.expert_noise else "")
    episodes = ("one episode per start" if spec.episodes is None
                else f"{spec.episodes} episode{'s' if spec.episodes != 1 else ''}")
    lines = [
        f"# Sweep {name}",
        "",
        f"- train: {', '.join(r.label for r in spec.train)} "
        f"({spec.demos} demonstrations each by the {expert} expert)",
        f"- test: {', '.join(r.label for r in spec.test)} ({episodes} each)",
        f"- N: {', '.join(map(str, spec.steps))}; seeds: {', '.join(map(str, spec.seeds))}",
        "- option sets: " + "; ".join(f"`{option}`: {_options_text(params)}"
                                      for option, params in spec.options.items()),
        "",
        f"Each entry: the mean over the {len(spec.seeds)} seeds of the per-episode means, "
        "then [min, max] over the seeds. results.csv has one row per seed.",
        "",
        "| options | N | test | " + " | ".join(METRICS) + " |",
        "| --- | ---: | --- | " + " | ".join("---:" for _ in METRICS) + " |",
    ]
    for option in spec.options:
        for n in spec.steps:
            for ref in spec.test:
                group = [r for r in rows
                         if r["options"] == option and r["N"] == n and r["test"] == ref.label]
                cells = [_spread([r[m] for r in group]) for m in METRICS]
                lines.append(f"| {option} | {n} | {ref.label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_results(spec: SweepSpec, rows: Sequence[dict], out: str | Path) -> list[Path]:
    """Write results.csv and summary.md into the folder ``out`` (created if missing)."""
    out = Path(out)
    return [
        write_atomic(out / RESULTS_FILE, results_csv(rows)),
        write_atomic(out / SUMMARY_FILE, summary_md(spec, rows)),
    ]
