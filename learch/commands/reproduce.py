"""``learch-nav reproduce [--quick] --out DIR``: the paper's experiments, figures and verdicts.

Runs :func:`learch.repro.experiments.run_all` and writes into DIR a CSV and a PNG per figure and
``RESULTS.md`` (tables, images by relative link, one verdict per paper claim) with
:func:`learch.repro.outputs.write_outputs`. Every file is written atomically. ``--jobs K`` runs
the experiments' units of work in K local processes, ``--cluster ADDRESS`` on a Dask cluster
(``local:K`` starts one here), with the same numbers as a serial run (docs/sweep.md).
"""

from __future__ import annotations

import time
from pathlib import Path

from learch.commands.common import output_folder
from learch.core.errors import UserError
from learch.repro.settings import FIGURES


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
    parser.add_argument("--skip-beyond", action="store_true",
                        help="leave out the 'Beyond the paper' part (shield, shared cost, "
                        "adaptive N on the world families; about 10 minutes; never part of "
                        "--quick)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--jobs", type=int, default=None, metavar="K",
                       help="run the units of work in K local processes (joblib)")
    where.add_argument("--cluster", default=None, metavar="ADDRESS",
                       help="run the units of work on the Dask scheduler at ADDRESS "
                       "(tcp://HOST:8786), or on a local cluster of K worker processes "
                       "started here (local:K)")
    parser.set_defaults(func=run)


def run(args) -> int:
    from learch.parallel import describe, parse_cluster
    from learch.repro import experiments
    from learch.repro.outputs import write_outputs

    if args.jobs is not None and args.jobs < 1:
        raise UserError(f"--jobs: must be at least 1, got {args.jobs}")
    if args.cluster is not None:
        parse_cluster(args.cluster)
    out = output_folder(args.out)
    sizes = experiments.QUICK if args.quick else experiments.FULL
    print(f"reproducing the paper's experiments ({sizes.name} sizes) on "
          f"{describe(args.jobs, args.cluster)}", flush=True)
    began = time.perf_counter()
    with _progress(disabled=args.no_progress) as progress:
        results = experiments.run_all(sizes, progress, jobs=args.jobs, cluster=args.cluster)
    write_outputs(results, out)
    if not (args.skip_beyond or args.quick):  # the quick run is the test suite's smoke test
        _beyond(out, quick=False, no_progress=args.no_progress)
    for claim in experiments.claims(results):
        print(f"{claim.figure:>12}  {claim.key:<22} {claim.verdict}")
    print(f"wrote {out / 'RESULTS.md'} and {len(FIGURES)} figures "
          f"in {time.perf_counter() - began:.0f} s")
    return 0


def _beyond(out: Path, quick: bool, no_progress: bool) -> None:
    """Append the "Beyond the paper" section to RESULTS.md and write its CSVs."""
    from learch.core.fileio import write_atomic
    from learch.repro.beyond_run import run_beyond, write_beyond

    def progress(message: str) -> None:
        if not no_progress:
            print(f"  beyond the paper: {message}", flush=True)

    tables = run_beyond(quick, progress)
    write_beyond(tables, out)
    results_md = out / "RESULTS.md"
    write_atomic(results_md, results_md.read_text(encoding="utf-8").rstrip("\n") + "\n\n"
                 + tables["markdown"].rstrip("\n") + "\n")


class _progress:
    """A tqdm bar counting the finished units of work, described by the last one."""

    def __init__(self, disabled: bool):
        self.disabled = disabled

    def __enter__(self):
        from tqdm import tqdm

        self.bar = tqdm(total=None, unit="unit", disable=self.disabled, dynamic_ncols=True,
                        bar_format="{desc} | {n_fmt} units, {elapsed}")
        return self

    def __call__(self, status: str) -> None:
        self.bar.set_description_str(status, refresh=False)
        self.bar.update(1)

    def __exit__(self, *exc) -> None:
        self.bar.close()
