"""Measure the help signal on the generated families (learch.repro.help_signal): choose the
thresholds on validation traces, report held-out precision and recall, print the markdown.

    python scripts/help_signal.py [--worlds K] [--heldout-worlds K] [--demos D] [--traces FILE]

``--traces FILE`` also writes every trace as JSON (plain data), to look at afterwards.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time

from learch.core.fileio import write_atomic
from learch.repro.beyond import BeyondSizes
from learch.repro.help_signal import POLICIES, heldout_traces, validation_traces
from learch.teach.help_scores import choose_thresholds, markdown, score


def _plain(traces: dict) -> dict:
    def signals(s):
        row = dataclasses.asdict(s)
        row["margin"] = None if math.isinf(row["margin"]) else row["margin"]
        return row
    return {label: [{"signals": [signals(s) for s in t.signals], "trouble": sorted(t.trouble),
                     "events": list(t.events)} for t in ts] for label, ts in traces.items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=1)
    parser.add_argument("--heldout-worlds", type=int, default=0)
    parser.add_argument("--demos", type=int, default=8)
    parser.add_argument("--starts", type=int, default=4)
    parser.add_argument("--variants", type=int, default=1)
    parser.add_argument("--max-ticks", type=int, default=None)
    parser.add_argument("--traces", default=None)
    args = parser.parse_args(argv)
    sizes = BeyondSizes(name="help", worlds=args.worlds, heldout_worlds=args.heldout_worlds,
                        demos=args.demos, validation_starts=args.starts,
                        validation_variants=args.variants, heldout_starts=args.starts,
                        max_ticks=args.max_ticks)
    began = time.perf_counter()

    def progress(message: str) -> None:
        print(f"[{time.perf_counter() - began:6.0f} s] {message}", file=sys.stderr, flush=True)

    validation = validation_traces(POLICIES, sizes, progress)
    pooled = [t for ts in validation.values() for t in ts]
    chosen, ranked = choose_thresholds(pooled)
    heldout = heldout_traces(POLICIES, sizes, progress)
    if args.traces:
        write_atomic(args.traces, json.dumps({"validation": _plain(validation),
                                              "heldout": _plain(heldout)}))
    print(markdown(chosen, ranked, heldout))
    print("Validation, chosen thresholds, per policy:\n")
    for label, ts in validation.items():
        s = score(ts, chosen)
        print(f"- {label}: {s.requests} requests, precision {s.precision:.2f}, recall "
              f"{s.recall:.2f} ({s.caught}/{s.events}), {s.false_per_50:.2f} false per 50 ticks")
    print(f"\n({sum(t.ticks for t in pooled)} validation ticks; "
          f"{time.perf_counter() - began:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
