"""What a teaching run writes (docs/design.md §8): ``teach.csv``, ``teach.png`` and the tables read
from them.

* ``teach.csv``: one row per (protocol, learner, seed, round), the columns of
  :data:`learch.teach.loop.COLUMNS` (held-out means after the round; round 0 = the seed
  demonstrations).
* ``teach.png`` (matplotlib): held-out success and collisions against teacher ticks, one line
  per protocol and learner (the mean over seeds of each seed's curve read at the same ticks)
  with its range over seeds shaded.
* :func:`at_ticks`: each session's curve read at given teacher ticks (the last round whose
  ticks do not exceed them), for the tables at fractions of a budget.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Sequence

from learch.core.fileio import write_atomic
from learch.teach.loop import COLUMNS

CURVES = (("success_rate", "held-out success"), ("collisions", "collisions per episode"))


def csv_text(rows: Sequence[dict]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(COLUMNS), lineterminator="\n",
                            extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buffer.getvalue()


def write_csv(rows: Sequence[dict], path: Path) -> Path:
    return write_atomic(Path(path), csv_text(rows))


def sessions(rows: Sequence[dict]) -> dict[tuple, list[dict]]:
    """Rows by (protocol, learner, seed), each in round order."""
    out: dict[tuple, list[dict]] = {}
    for row in rows:
        out.setdefault((row["protocol"], row["learner"], int(row["seed"])), []).append(row)
    for key in out:
        out[key].sort(key=lambda r: int(r["round"]))
    return out


def value_at(curve: Sequence[dict], ticks: float, metric: str) -> float:
    """``metric`` of the last round of ``curve`` with at most ``ticks`` teacher ticks."""
    reached = [r for r in curve if float(r["teacher_ticks"]) <= ticks]
    return float(reached[-1][metric]) if reached else math.nan


def at_ticks(rows: Sequence[dict], ticks_of: dict, fractions: Sequence[float],
             metrics: Sequence[str] = ("success_rate", "collisions", "avoidable_collisions")
             ) -> list[dict]:
    """Per (protocol, learner) and fraction: the mean over seeds of each session's metrics at
    ``fraction * ticks_of[seed]`` teacher ticks, with the ticks actually spent."""
    grouped: dict[tuple, list] = {}
    for (protocol, learner, seed), curve in sessions(rows).items():
        grouped.setdefault((protocol, learner), []).append((seed, curve))
    table = []
    for (protocol, learner), runs in grouped.items():
        for fraction in fractions:
            row = {"protocol": protocol, "learner": learner, "fraction": fraction}
            for metric in (*metrics, "teacher_ticks"):
                values = [value_at(c, fraction * ticks_of[s], metric) for s, c in runs]
                values = [v for v in values if not math.isnan(v)]
                row[metric] = sum(values) / len(values) if values else math.nan
            table.append(row)
    return table


def plot(rows: Sequence[dict], path: Path, title: str = "") -> Path:
    """``teach.png`` (module docstring), written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grouped: dict[tuple, list] = {}
    for (protocol, learner, _seed), curve in sessions(rows).items():
        grouped.setdefault((protocol, learner), []).append(curve)
    figure, axes = plt.subplots(1, len(CURVES), figsize=(11, 4.2))
    for axis, (metric, label) in zip(axes, CURVES):
        for (protocol, learner), curves in sorted(grouped.items()):
            grid = sorted({float(r["teacher_ticks"]) for c in curves for r in c})
            grid = [t for t in grid if all(float(c[0]["teacher_ticks"]) <= t for c in curves)]
            values = [[value_at(c, t, metric) for c in curves] for t in grid]
            mean = [sum(v) / len(v) for v in values]
            line, = axis.plot(grid, mean, label=f"{protocol} ({learner})", drawstyle="steps-post")
            axis.fill_between(grid, [min(v) for v in values], [max(v) for v in values],
                              step="post", alpha=0.15, color=line.get_color())
        axis.set_xlabel("teacher ticks (commands the teacher drove)")
        axis.set_ylabel(label)
        axis.grid(alpha=0.3)
    axes[0].set_ylim(-0.05, 1.05)
    axes[0].legend(fontsize=8)
    if title:
        figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100)
    plt.close(figure)
    return write_atomic(Path(path), buffer.getvalue())


def markdown_table(table: Sequence[dict]) -> str:
    lines = ["| protocol | learner | share of the budget | teacher ticks | held-out success | "
             "collisions | avoidable |", "|---|---|---|---|---|---|---|"]
    for r in table:
        lines.append(f"| {r['protocol']} | {r['learner']} | {r['fraction']:.0%} | "
                     f"{r['teacher_ticks']:.0f} | {r['success_rate']:.2f} | "
                     f"{r['collisions']:.2f} | {r['avoidable_collisions']:.2f} |")
    return "\n".join(lines)


__all__ = ["at_ticks", "csv_text", "markdown_table", "plot", "sessions", "value_at",
           "write_csv"]
