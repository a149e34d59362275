"""``learch-nav export`` and ``learch-nav import``: demonstrations as Minari datasets and back
(DESIGN §4; docs/minari.md).

``export --demos DIR --format minari --dataset-id learch-nav/<scenario>/<name>-v<N> [--out PATH]``
writes the folder's demonstrations of that scenario as one dataset of the Gymnasium environment
``learch-nav/<scenario>-v0``; ``import --dataset ID|PATH --out DIR`` writes a dataset's
episodes back as demonstration files, each checked as a file is. Both need the optional extra
``learch-nav[minari]`` (:mod:`learch.gym.minari`), imported only when they run.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from learch.core.errors import UserError
from learch.demos.files import dumps, demonstration_filename, load_folder, save_demonstration

FORMATS = ("minari",)


class DatasetArgumentError(UserError):
    """A bad argument to ``learch-nav export`` or ``import``."""


def register(subparsers) -> None:
    export = subparsers.add_parser(
        "export",
        help="write a folder's demonstrations of one scenario as a Minari dataset",
        description="Write the demonstrations of one bundled scenario found in a folder as a "
                    "Minari dataset of the Gymnasium environment learch-nav/<scenario>-v0 "
                    "(needs the extra: pip install 'learch-nav[minari]').",
    )
    export.add_argument("--demos", required=True, type=Path, metavar="DIR",
                        help="the folder of demonstration files")
    export.add_argument("--format", required=True, choices=FORMATS,
                        help="the format of the dataset (minari)")
    export.add_argument("--dataset-id", required=True, metavar="ID",
                        help="learch-nav/<scenario>/<name>-v<version>, for example "
                             "learch-nav/complex/expert-v0; only that scenario's "
                             "demonstrations are exported")
    export.add_argument("--out", type=Path, metavar="PATH",
                        help="the dataset's folder (default: Minari's local datasets, "
                             "$MINARI_DATASETS_PATH or ~/.minari/datasets, where "
                             "minari.load_dataset(ID) finds it); never overwritten")
    export.set_defaults(func=run_export)

    load = subparsers.add_parser(
        "import",
        help="write a Minari dataset's episodes as demonstration files",
        description="Write every episode of a Minari dataset exported by learch-nav back as "
                    "a demonstration file, each checked as a file is (needs the extra: "
                    "pip install 'learch-nav[minari]').",
    )
    load.add_argument("--dataset", required=True, metavar="ID_OR_PATH",
                      help="a dataset's folder, or the id of one of Minari's local datasets "
                           "(never downloaded)")
    load.add_argument("--out", required=True, type=Path, metavar="DIR",
                      help="the folder for the demonstration files (created if needed)")
    load.set_defaults(func=run_import)


def run_export(args: argparse.Namespace) -> int:
    from learch.gym import minari as datasets  # needs gymnasium: only when it runs

    scenario, _, _ = datasets.parse_dataset_id(args.dataset_id)
    datasets.minari_module()
    if not args.demos.is_dir():
        raise DatasetArgumentError(f"--demos: {args.demos}: no such folder")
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
        raise DatasetArgumentError(
            f"--demos: {args.demos}: no demonstration of {scenario!r} to export "
            f"({len(demos)} demonstrations of other scenarios, {len(warnings)} files skipped)"
        )
    path = datasets.export_dataset(chosen, args.dataset_id, args.out)
    steps = sum(len(demo) for demo in chosen)
    print(f"exported {len(chosen)} demonstrations of {scenario!r} ({steps} steps) as "
          f"{args.dataset_id} -> {path}"
          + (f"; left out {others} of other scenarios" if others else ""))
    return 0


def run_import(args: argparse.Namespace) -> int:
    from learch.gym import minari as datasets  # needs gymnasium: only when it runs

    if args.out.exists() and not args.out.is_dir():
        raise DatasetArgumentError(f"--out: {args.out} is a file, not a folder")
    demos = list(datasets.read_dataset(args.dataset))  # every episode checked before any write
    written = already = 0
    for demo in demos:
        data = dumps(demo)
        existing = args.out / demonstration_filename(demo, data)
        if existing.is_file() and existing.read_bytes() == data:
            already += 1
            continue
        save_demonstration(demo, args.out)
        written += 1
    print(f"imported {len(demos)} demonstrations from {args.dataset} into {args.out}: "
          f"{written} written, {already} already there")
    return 0
