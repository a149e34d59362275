"""``learch-nav bench``: act() latency, training-iteration cost and memory (see
:mod:`learch.repro.bench`); ``--scale``: the demonstrator and the learner on open worlds of
side 25, 50 and 100 (see :mod:`learch.repro.scale`)."""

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
        "instances, one N=5 iteration on 20,000 instances, peak memory, the Gymnasium "
        "environment's steps/s beside a do-nothing env and the batched one's; reports whether each "
        "target is met. With --scale: the demonstrator and the learner on generated open worlds "
        "of side 25, 50 and 100 instead.",
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--quick", action="store_true",
                        help="a smoke run with a tenth of the instances and few calls "
                        "(figures not judged against the targets)")
    parser.add_argument("--seed", type=int, default=0, help="the learner's random state")
    parser.add_argument("--scale", action="store_true",
                        help="measure the demonstrator and the learner on open S x S worlds "
                        "(S = 25, 50, 100; each measurement in its own process)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from learch.repro.bench import format_table, run_benchmark
    from learch.repro.scale import format_scale, run_scale

    def progress(message: str) -> None:
        print(f"bench: {message}", file=sys.stderr, flush=True)

    if args.scale:
        result, text = run_scale(quick=args.quick, seed=args.seed, progress=progress), format_scale
    else:
        result = run_benchmark(quick=args.quick, seed=args.seed, progress=progress)
        text = format_table
    if args.json:
        json.dump(result, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(text(result))
    return 0
