"""Where a sweep's cells run: in this process, in local processes (joblib), on a Dask cluster.

Every executor gets the same two plain arguments per cell, the spec's data and the cell key,
and hands back ``(key, rows)`` in whatever order cells finish; :func:`run_cells` collects them
by key, so the result never depends on that order. What travels to a worker is the function
:func:`learch.sweep.cell.keyed_cell` (by name: the worker imports it from its own installed
learch-nav) and plain data; what comes back is plain data.

Dask (``dask.distributed``) is imported only when a cluster is asked for.
"""

from __future__ import annotations

import logging
import sys
from typing import Iterator, Sequence

from learch import UserError
from learch.sweep.cell import keyed_cell

logger = logging.getLogger(__name__)

CONNECT_TIMEOUT = "10s"
"""How long to wait for a cluster's scheduler to answer."""

INSTALL_HINT = "pip install 'learch-nav[cluster]' (or: pip install \"dask[distributed]\")"

Key = tuple[int, str, int]


def parse_cluster(text: str) -> tuple[str, int | str]:
    """``("local", K)`` for ``local:K``; otherwise ``("address", text)``."""
    if text.startswith("local:") or text == "local":
        count = text.partition(":")[2]
        if not count.isdigit() or int(count) < 1:
            raise UserError(f"--cluster: expected local:K with K a number of workers >= 1, "
                            f"got {text!r}")
        return "local", int(count)
    if not text.strip():
        raise UserError("--cluster: expected a scheduler address (tcp://HOST:8786) or local:K")
    return "address", text


def describe(jobs: int | None, cluster: str | None) -> str:
    """Where the cells run, for the command's first line."""
    if cluster is not None:
        kind, value = parse_cluster(cluster)
        if kind == "local":
            return f"a local Dask cluster of {value} worker processes"
        return f"the Dask cluster at {value}"
    if jobs is not None:
        return f"{jobs} local processes"
    return "this process"


def run_cells(job: dict, cells: Sequence[Key], *, jobs: int | None = None,
              cluster: str | None = None, progress: bool | None = None) -> dict[Key, list[dict]]:
    """Run every cell and return its rows by key (``progress``: tqdm's ``disable`` inverted;
    ``None`` shows the bar on a terminal only)."""
    from tqdm import tqdm

    if jobs is not None and cluster is not None:
        raise ValueError("give jobs or cluster, not both")
    cells = [tuple(cell) for cell in cells]
    if cluster is not None:
        finished = _dask(job, cells, cluster)
    elif jobs is not None:
        finished = _joblib(job, cells, jobs)
    else:
        finished = _serial(job, cells)
    results: dict[Key, list[dict]] = {}
    disable = None if progress is None else not progress
    with tqdm(total=len(cells), desc="cells", unit="cell", file=sys.stderr, disable=disable,
              leave=False) as bar:
        for key, rows in finished:
            results[key] = rows
            bar.update(1)
    missing = [cell for cell in cells if cell not in results]
    if missing:
        raise RuntimeError(f"{len(missing)} cells returned no result, e.g. {missing[0]}")
    return results


def _serial(job: dict, cells: Sequence[Key]) -> Iterator[tuple[Key, list[dict]]]:
    for cell in cells:
        yield keyed_cell(job, list(cell))


def _joblib(job: dict, cells: Sequence[Key], jobs: int) -> Iterator[tuple[Key, list[dict]]]:
    if jobs < 1:
        raise UserError(f"--jobs: must be at least 1, got {jobs}")
    try:
        from joblib import Parallel, delayed
    except ImportError:
        raise UserError(f"--jobs needs joblib: {INSTALL_HINT}") from None
    parallel = Parallel(n_jobs=jobs, return_as="generator_unordered")
    yield from parallel(delayed(keyed_cell)(job, list(cell)) for cell in cells)


def _dask(job: dict, cells: Sequence[Key], cluster: str) -> Iterator[tuple[Key, list[dict]]]:
    kind, value = parse_cluster(cluster)
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise UserError(f"--cluster needs dask.distributed: {INSTALL_HINT}") from None
    local = None
    if kind == "local":
        local = LocalCluster(n_workers=value, processes=True, threads_per_worker=1,
                             host="127.0.0.1", dashboard_address=None,
                             silence_logs=logging.ERROR)
        address = local
    else:
        address = value
    try:
        try:
            client = Client(address, timeout=CONNECT_TIMEOUT)
        except (OSError, ValueError) as error:
            raise UserError(f"--cluster: cannot reach the scheduler at {value}: "
                            f"{str(error).splitlines()[0] if str(error) else type(error).__name__}") from None
        try:
            logger.info("sweep on %s (%d workers)", client.scheduler.address,
                        len(client.scheduler_info().get("workers", {})))
            futures = client.map(keyed_cell, [job] * len(cells), [list(c) for c in cells],
                                 pure=False)
            for future in as_completed(futures):
                yield future.result()
        finally:
            client.close()
    finally:
        if local is not None:
            local.close()
