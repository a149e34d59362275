"""Where a sweep's cells run: in this process, in local processes (joblib), on a Dask cluster.

The cells go through the runner ``learch-nav reproduce`` shares (:mod:`learch.parallel`):
every executor gets the same two plain arguments per cell, the spec's data and the cell key,
and hands back ``(key, rows)`` in whatever order cells finish; :func:`run_cells` collects them
by key, so the result never depends on that order. What travels to a worker is the function
:func:`learch.sweep.cell.run_cell` (by name: the worker imports it from its own installed
learch-nav) and plain data; what comes back is plain data.

Dask (``dask.distributed``) is imported only when a cluster is asked for.
"""

from __future__ import annotations

import sys
from typing import Sequence

from learch.parallel import CONNECT_TIMEOUT, INSTALL_HINT, describe, parse_cluster, run_tasks
from learch.sweep.cell import run_cell

Key = tuple[int, str, int]


def run_cells(job: dict, cells: Sequence[Key], *, jobs: int | None = None,
              cluster: str | None = None, progress: bool | None = None) -> dict[Key, list[dict]]:
    """Run every cell and return its rows by key (``progress``: tqdm's ``disable`` inverted;
    ``None`` shows the bar on a terminal only)."""
    from tqdm import tqdm

    if jobs is not None and cluster is not None:
        raise ValueError("give jobs or cluster, not both")
    cells = [tuple(cell) for cell in cells]
    disable = None if progress is None else not progress
    with tqdm(total=len(cells), desc="cells", unit="cell", file=sys.stderr, disable=disable,
              leave=False) as bar:
        return run_tasks(run_cell, job, cells, jobs=jobs, cluster=cluster,
                         done=lambda _: bar.update(1))


__all__ = ["CONNECT_TIMEOUT", "INSTALL_HINT", "Key", "describe", "parse_cluster", "run_cells"]
