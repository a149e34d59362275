"""``learch-nav bench``: act() latency, training-iteration cost and memory (see :mod:`learch.repro.bench`)."""

from __future__ import annotations

import argparse
import json
import sys


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "bench",
        help="benchmark act() latency, training iterations and memory on 'complex'",
        description="Benchmark on the bundled 'complex' scenario: act() latency for N = 1..5 "
        "(fast and exhaustive search), one training iteration at N = 1 and 5 for 500 and 2,000 "
        "instances, peak memory; reports whether each target is met.",
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--quick", action="store_true",
                        help="a smoke run with a tenth of the instances and few calls "
                        "(figures not judged against the targets)")
    parser.add_argument("--seed", type=int, default=0, help="the learner's random state")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from learch.repro.bench import format_table, run_benchmark

    def progress(message: str) -> None:
        print(f"bench: {message}", file=sys.stderr, flush=True)

    result = run_benchmark(quick=args.quick, seed=args.seed, progress=progress)
    if args.json:
        json.dump(result, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(format_table(result))
    return 0
