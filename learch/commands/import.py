"""``learch-nav import``: a Minari dataset's episodes as demonstration files (docs/design.md §4;
docs/minari.md).

``import --dataset ID|PATH --out DIR`` writes every episode of a dataset that ``learch-nav
export`` wrote back as a demonstration file, each checked as a file is, all of them before any
is written; a file already in ``DIR`` with the same bytes is not written again. It needs the
optional extra ``learch-nav[minari]`` (:mod:`learch.gym.minari`), imported only when it runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from learch.core.errors import UserError
from learch.demos.files import demonstration_filename, dumps, save_demonstration


class ImportArgumentError(UserError):
    """A bad argument to ``learch-nav import``."""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "import",
        help="write a Minari dataset's episodes as demonstration files",
        description="Write every episode of a Minari dataset exported by learch-nav back as "
                    "a demonstration file, each checked as a file is (needs the extra: "
                    "pip install 'learch-nav[minari]').",
    )
    parser.add_argument("--dataset", required=True, metavar="ID_OR_PATH",
                      help="a dataset's folder, or the id of one of Minari's local datasets "
                           "(never downloaded)")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR",
                      help="the folder for the demonstration files (created if needed)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from learch.gym import minari as datasets  # needs gymnasium: only when it runs

    if args.out.exists() and not args.out.is_dir():
        raise ImportArgumentError(f"--out: {args.out} is a file, not a folder")
    demos = datasets.read_dataset(args.dataset)  # every episode checked before any write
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
