"""Feed thousands of seeded malformed files to the file loaders and print what happened.

    python scripts/fuzz.py --count 2000 --seed 0            # every loader, the table
    python scripts/fuzz.py --loader scenario --seed 0 --case 17 --show   # one case again

Each file must give a one-line user error naming the file, or load a valid object, within
2 s of CPU time and 300 MB of memory (tests/fuzzing.py; tests/test_fuzz.py runs a few hundred
per loader in the suite). Exits with status 1 when any file does not.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

import fuzzing  # noqa: E402 - the generator shared with tests/test_fuzz.py


def _show(loader: str, seed: int, index: int) -> int:
    with tempfile.TemporaryDirectory() as folder:
        seeds = fuzzing.LOADERS[loader].seeds(Path(folder))
        data, names = fuzzing.case(seeds, seed, loader, index)
        print(f"mutations: {', '.join(names)}; {len(data):,} bytes; first 600:")
        print(repr(data[:600]))
        name = f"case{index}.{'yaml' if index % 3 else 'json'}"
        result = fuzzing.run_one(fuzzing.LOADERS[loader], data, name)
    print(f"{result.outcome}: {result.detail} ({result.seconds:.3f} s CPU, "
          f"{result.peak_bytes / 2**20:.1f} MB peak)")
    return 0 if result.outcome in ("one-line error", "loaded anyway") else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=2000, help="files per loader")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--loader", action="append", choices=sorted(fuzzing.LOADERS),
                        help="only this loader (repeatable; default: all)")
    parser.add_argument("--case", type=int, help="run this one case (with --show: print it)")
    parser.add_argument("--show", action="store_true")
    args = parser.parse_args(argv)
    loaders = args.loader or list(fuzzing.LOADERS)
    if args.case is not None:
        return max(_show(loader, args.seed, args.case) for loader in loaders)
    failures = []
    rows = []
    for loader in loaders:
        slowest = [0.0, 0]

        def note(index, names, result, loader=loader, slowest=slowest):
            slowest[0] = max(slowest[0], result.seconds)
            slowest[1] = max(slowest[1], result.peak_bytes)
            if result.outcome not in ("one-line error", "loaded anyway"):
                failures.append(f"{loader} case {index} ({'+'.join(names)}): {result.outcome}: "
                                f"{result.detail}")

        began = time.perf_counter()
        counts = fuzzing.run(loader, args.count, args.seed, on_result=note)
        rows.append((loader, args.count, counts, slowest, time.perf_counter() - began))
    header = ["loader", "tried", *fuzzing.OUTCOMES, "slowest (CPU s)", "largest peak (MB)",
              "wall s"]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for loader, tried, counts, (seconds, peak), wall in rows:
        cells = [loader, tried, *(counts[o] for o in fuzzing.OUTCOMES),
                 f"{seconds:.3f}", f"{peak / 2**20:.1f}", f"{wall:.0f}"]
        print("| " + " | ".join(str(c) for c in cells) + " |")
    for line in failures[:50]:
        print(line)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
