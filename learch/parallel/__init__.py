"""Where independent tasks run: in this process, in local processes (joblib), on a Dask cluster.

:mod:`learch.parallel.runner` runs a task function over a list of keys, each task a pure
function of plain data, and collects the results by key, so they never depend on the order
tasks finish in. ``learch-nav sweep`` (:mod:`learch.sweep`) and ``learch-nav reproduce``
(:mod:`learch.repro`) both run their work through it (docs/sweep.md).

Sits below :mod:`learch.repro` and :mod:`learch.sweep` in the layering and imports only
:mod:`learch.core` (and joblib or ``dask.distributed`` when they are asked for).
"""

from __future__ import annotations

from learch.parallel.runner import (
    CONNECT_TIMEOUT, INSTALL_HINT, Runner, check_environment, describe, environment,
    parse_cluster, run_tasks,
)

__all__ = [
    "CONNECT_TIMEOUT", "INSTALL_HINT", "Runner", "check_environment", "describe", "environment",
    "parse_cluster", "run_tasks",
]
