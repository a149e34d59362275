"""Demonstrations: the record (scenario, start, commands, source) and its YAML/JSON files.

DESIGN §4. May import :mod:`learch.core` only. Files are written atomically and checked by
replaying them on load.
"""

from learch.demos.files import (
    Demonstration,
    DemonstrationError,
    dumps,
    load_demonstration,
    load_folder,
    loads,
    save_demonstration,
)

__all__ = [
    "Demonstration", "DemonstrationError", "dumps", "load_demonstration", "load_folder", "loads",
    "save_demonstration",
]
