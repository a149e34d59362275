"""``learch-nav demo``: write scripted demonstrations of a scenario (docs/design.md §4).

``--expert`` runs :class:`learch.expert.demonstrator.Demonstrator`; demonstration ``i`` of ``--count``
uses seed ``--seed + i`` (which picks its start among the scenario's starts and drives the
noise). Human demonstrations are made in the app (``learch-nav serve``).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from learch.expert.demonstrator import SEARCHES, STYLES, Demonstrator
from learch.demos.files import save_demonstration
from learch.core.errors import UserError
from learch.core.fileio import writable_folder
from learch.core.scenario import load_scenario


class DemoError(UserError):
    """A bad argument to ``learch-nav demo``."""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "demo",
        help="write scripted demonstrations of a scenario",
        description="Write demonstrations of a scenario by the scripted demonstrator, one "
                    "file each (human demonstrations are made in the app).",
    )
    parser.add_argument(
        "--scenario", required=True, metavar="NAME_OR_PATH",
        help="a bundled scenario's name (see 'learch-nav scenarios') or a YAML file",
    )
    parser.add_argument(
        "--expert", action="store_true",
        help="use the scripted demonstrator (required: human demonstrations are made in the app)",
    )
    parser.add_argument(
        "--style", default="smooth", choices=STYLES,
        help="the demonstrator's driving style (default smooth)",
    )
    parser.add_argument(
        "--noise", type=float, default=0.0, metavar="P",
        help="chance per tick of a safe but different command, in [0, 1] (default 0)",
    )
    parser.add_argument(
        "--search", default="forward", choices=SEARCHES,
        help="how big worlds are planned: forward (space-time A*, the default) or intervals "
             "(safe intervals per cell: the same plans, slower on every world measured)",
    )
    parser.add_argument("--count", type=int, default=1, metavar="K",
                        help="number of demonstrations (default 1)")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="seed of the first demonstration; the next use S+1, ... (default 0)")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR",
                        help="folder for the demonstration files (created if needed)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not args.expert:
        raise DemoError(
            "--expert: required; human demonstrations are made in the app (learch-nav serve)"
        )
    if args.count < 1:
        raise DemoError(f"--count: must be at least 1, got {args.count}")
    if not (math.isfinite(args.noise) and 0 <= args.noise <= 1):
        raise DemoError(f"--noise: must be in [0, 1], got {args.noise}")
    if args.out.exists() and not args.out.is_dir():
        raise DemoError(f"--out: {args.out} is a file, not a folder")
    writable_folder(args.out, "--out")
    scenario = load_scenario(args.scenario)
    demonstrator = Demonstrator(style=args.style, noise=args.noise, search=args.search)
    for i in range(args.count):
        seed = args.seed + i
        demo = demonstrator.demonstrate(scenario, seed=seed)
        path = save_demonstration(demo, args.out)
        final = demo.worlds()[-1]
        print(
            f"[{i + 1}/{args.count}] seed {seed}: start {list(demo.start)}, {len(demo)} ticks, "
            f"{final.collisions} collisions -> {path}",
            flush=True,
        )
    return 0
