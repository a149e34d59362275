"""``learch-nav export``: a folder's demonstrations of one scenario as a Minari dataset
(docs/design.md §4; docs/minari.md).

``export --demos DIR --format minari --dataset-id learch-nav/<scenario>/<name>-v<N> [--out PATH]``
writes the folder's demonstrations of that scenario as one dataset of the Gymnasium environment
``learch-nav/<scenario>-v0`` (``learch-nav import`` reads it back). It needs the optional extra
``learch-nav[minari]`` (:mod:`learch.gym.minari`), imported only when it runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from learch import __version__
from learch.core.errors import UserError
from learch.demos.files import load_folder

FORMATS = ("minari",)


class ExportError(UserError):
    """A bad argument to ``learch-nav export``."""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "export",
        help="write a folder's demonstrations of one scenario as a Minari dataset",
        description="Write the demonstrations of one bundled scenario found in a folder as a "
                    "Minari dataset of the Gymnasium environment learch-nav/<scenario>-v0 "
                    "(needs the extra: pip install 'learch-nav[minari]').",
    )
    parser.add_argument("--demos", required=True, type=Path, metavar="DIR",
                        help="the folder of demonstration files")
    parser.add_argument("--format", required=True, choices=FORMATS,
                        help="the format of the dataset (minari)")
    parser.add_argument("--dataset-id", required=True, metavar="ID",
                        help="learch-nav/<scenario>/<name>-v<version>, for example "
                             "learch-nav/complex/expert-v0; only that scenario's "
                             "demonstrations are exported")
    parser.add_argument("--out", type=Path, metavar="PATH",
                        help="the dataset's folder (default: Minari's local datasets, "
                             "$MINARI_DATASETS_PATH or ~/.minari/datasets, where "
                             "minari.load_dataset(ID) finds it); never overwritten")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from learch.gym import minari as datasets  # needs gymnasium: only when it runs

    scenario, _, _ = datasets.parse_dataset_id(args.dataset_id)
    datasets.minari_module()
    if not args.demos.is_dir():
        raise ExportError(f"--demos: {args.demos}: no such folder")
    demos, warnings = load_folder(args.demos)
    for line in warnings:
        print(f"learch-nav: {line}", file=sys.stderr)
    chosen = [demo for demo in demos if demo.scenario.name == scenario]
    empty = [demo for demo in chosen if not demo.commands]
    for demo in empty:
        print(f"learch-nav: skipped a demonstration of {scenario!r} with no commands "
              f"(created {demo.created}): a Minari episode has at least one step", file=sys.stderr)
    chosen = [demo for demo in chosen if demo.commands]
    others = len(demos) - len(chosen) - len(empty)
    if not chosen:
        raise ExportError(
            f"--demos: {args.demos}: no demonstration of {scenario!r} to export "
            f"({len(demos)} demonstrations of other scenarios, {len(warnings)} files skipped)"
        )
    path = datasets.export_dataset(chosen, args.dataset_id, args.out,
                                  exporter=f"learch-nav {__version__}")
    steps = sum(len(demo) for demo in chosen)
    print(f"exported {len(chosen)} demonstrations of {scenario!r} ({steps} steps) as "
          f"{args.dataset_id} -> {path}"
          + (f"; left out {others} of other scenarios" if others else ""))
    return 0
