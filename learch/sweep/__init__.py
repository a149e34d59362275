"""Experiment grids: every (seed, option set, N) cell demonstrates, trains and evaluates
(docs/design.md §3-§5), serially, in local processes or on a Dask cluster, with the same numbers.

* :mod:`learch.sweep.spec`: the spec file (docs/sweep.md) and its checks (:class:`SpecError`);
* :mod:`learch.sweep.cell`: one cell as a pure function of plain data (:func:`run_cell`);
* :mod:`learch.sweep.runners`: where cells run (this process, joblib, ``dask.distributed``);
* :mod:`learch.sweep.report`: results.csv and summary.md.

Sits beside :mod:`learch.repro` in the layering: it uses the package's face (``from learch
import Learch, ...``) and :mod:`learch.core`, and only ``learch.commands`` imports it.
"""

from __future__ import annotations

from pathlib import Path

from learch.sweep.cell import COLUMNS, KEY_COLUMNS, METRICS, run_cell
from learch.sweep.report import results_csv, sorted_rows, summary_md, write_results
from learch.sweep.runners import run_cells
from learch.sweep.spec import SpecError, SweepSpec, load_spec, parse_spec


def run_sweep(spec: SweepSpec, *, jobs: int | None = None, cluster: str | None = None,
              progress: bool | None = None) -> list[dict]:
    """Run every cell of ``spec`` (serially; with ``jobs`` local processes; or on the Dask
    ``cluster``, an address or ``local:K``) and return the rows in the canonical order."""
    results = run_cells(spec.to_data(), spec.cells(), jobs=jobs, cluster=cluster,
                        progress=progress)
    return sorted_rows(spec, results)


def sweep(spec_path: str | Path, out: str | Path, **kwargs) -> list[Path]:
    """Load the spec file, run it (:func:`run_sweep`'s keywords) and write its files into
    ``out``; returns the paths written."""
    spec = load_spec(spec_path)
    return write_results(spec, run_sweep(spec, **kwargs), out)


__all__ = [
    "COLUMNS", "KEY_COLUMNS", "METRICS", "SpecError", "SweepSpec", "load_spec", "parse_spec",
    "results_csv", "run_cell", "run_cells", "run_sweep", "sorted_rows", "summary_md", "sweep",
    "write_results",
]
