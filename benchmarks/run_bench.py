"""Run the learch-nav benchmark: ``python benchmarks/run_bench.py [--json] [--quick] [--scale]``.

The code lives in :mod:`learch.repro.bench` so that ``learch-nav bench`` works from a plain install;
this script is the same as that command.
"""

import sys

from learch.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
