"""Write the bundled held-out worlds of each family: static_scenarios/<family>-heldout.yaml.

Each is ``learch.repro.families.generate(family, 1000, name="<family>-heldout")``: seed 1000
(``learch.repro.beyond_worlds.HELDOUT_WORLD_SEED``) is used for nothing else, so no training
or validation world shares it. They are for reporting only, never for choosing a default.

    python scripts/make_heldout_worlds.py           # (re)write the three files
    python scripts/make_heldout_worlds.py --check   # exit 1 if a file differs from its seed
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from learch.core.fileio import write_atomic
from learch.repro.beyond_worlds import heldout_world_name, heldout_world_text
from learch.repro.families import FAMILIES

FOLDER = Path(__file__).resolve().parent.parent / "static_scenarios"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="only compare the files with what their seed generates")
    args = parser.parse_args(argv)
    stale = []
    for family in FAMILIES:
        path = FOLDER / f"{heldout_world_name(family)}.yaml"
        text = heldout_world_text(family)
        if args.check:
            if not path.is_file() or path.read_text(encoding="utf-8") != text:
                stale.append(path.name)
            continue
        write_atomic(path, text)
        print(f"wrote {path}")
    if stale:
        print(f"out of date: {', '.join(stale)} (run scripts/make_heldout_worlds.py)",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
