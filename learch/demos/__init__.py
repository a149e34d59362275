"""Demonstrations: the record (scenario, start, commands, source) and its YAML/JSON files.

docs/design.md §4. May import :mod:`learch.core` only. Modules: ``record`` (:class:`Demonstration`),
``files`` (bytes, files and folders, written atomically), ``checks`` (every check on load,
replay included).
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
