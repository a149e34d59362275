"""``learch-nav sweep``: run an experiment grid from a spec file (docs/sweep.md).

Every cell (seed x option set x N) demonstrates with the scripted expert, trains LEARCH and
evaluates it on each test scenario (docs/design.md §3-§5); ``--jobs K`` runs cells in K local
processes, ``--cluster ADDRESS`` on a Dask cluster (``local:K`` starts one here), with the same
results.csv and summary.md as a serial run. A progress bar over cells shows on a terminal.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from learch.core.errors import UserError
from learch.core.fileio import writable_folder


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "sweep",
        help="run an experiment grid (seeds x option sets x N) from a spec file",
        description="Demonstrate, train and evaluate every cell of the grid in SPEC "
        "(seeds x option sets x N) and write DIR/results.csv and DIR/summary.md. "
        "The files are the same whether cells run serially, in local processes or on a "
        "Dask cluster.",
    )
    parser.add_argument("spec", type=Path, metavar="SPEC.yaml", help="the sweep spec file")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR",
                        help="folder for results.csv and summary.md (created if missing)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--jobs", type=int, default=None, metavar="K",
                       help="run cells in K local processes (joblib)")
    where.add_argument("--cluster", default=None, metavar="ADDRESS",
                       help="run cells on the Dask scheduler at ADDRESS (tcp://HOST:8786), "
                       "or on a local cluster of K worker processes started here (local:K)")
    parser.set_defaults(func=run)


def _count(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def run(args: argparse.Namespace) -> int:
    from learch.sweep import load_spec, run_sweep, write_results
    from learch.sweep.runners import describe, parse_cluster

    if args.jobs is not None and args.jobs < 1:
        raise UserError(f"--jobs: must be at least 1, got {args.jobs}")
    if args.cluster is not None:
        parse_cluster(args.cluster)
    spec = load_spec(args.spec)
    writable_folder(args.out, "--out")  # before the sweep: a folder it cannot write loses nothing
    cells = spec.cells()
    print(f"{_count(len(cells), 'cell')} ({_count(len(spec.seeds), 'seed')} x "
          f"{_count(len(spec.options), 'option set')} x {len(spec.steps)} N), "
          f"{_count(len(spec.test), 'test scenario')} each, on "
          f"{describe(args.jobs, args.cluster)}", flush=True)
    began = time.perf_counter()
    rows = run_sweep(spec, jobs=args.jobs, cluster=args.cluster)
    elapsed = time.perf_counter() - began
    paths = write_results(spec, rows, args.out)
    print(f"{_count(len(cells), 'cell')} in {elapsed:.1f} s")
    for path in paths:
        print(f"wrote {path}")
    return 0
