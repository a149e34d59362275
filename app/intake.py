"""What the app checks in a demonstration file before the loader replays it (DESIGN §4, §6).

The loader (:mod:`learch.demos.files`) replays every command of a file, and resolves the
scenario it names, by bundled name or by the path recorded in ``scenario_path``. An uploaded
file comes from anyone who can reach the page, so before any of that the app reads the
file's mapping and refuses:

* a scenario file (it has a ``map``, no ``format``): said in so many words;
* a ``scenario_path`` that is not a file in the bundled scenarios' folder or in the data
  folder: one message, the same whatever the path names (whether it exists, what is in it);
* more commands than the scenario's ``horizon``: no episode is longer, and the replay of an
  endless one took gigabytes. Saved files are held to the same limit at start;
* more bytes than a demonstration can need (:func:`max_bytes`: its fields and one letter per
  tick of the horizon, with room to spare; :data:`UNKNOWN_BYTES` while the scenario is not
  known): the loader's YAML parser is pure Python and took 25 s on a 900 kB list.

This module reads with libyaml when PyYAML has it (a hundred times faster). A file that does
not read as a mapping is left to the loader, which says what is wrong, if it is small.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from app.errors import UploadError
from learch.core.scenario import Scenario, bundled_dir

SCENARIO_KEYS = frozenset({"map", "waypoints", "agents", "robot", "starts", "horizon",
                           "open_edges"})
"""Top-level keys of a scenario file that a demonstration never has."""
MAX_PATH_CHARS = 1024
FIELD_BYTES = 4096
"""Room for a demonstration file's fields besides its command letters (a long
``scenario_path``, JSON indentation)."""
UNKNOWN_BYTES = 65_536
"""At most this much reaches the loader while the file's scenario is not known."""
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def mapping(raw: bytes) -> dict | None:
    """The file's top-level mapping, or ``None`` if it is not YAML/JSON holding one.

    What libyaml cannot read is read again as the loader reads it (PyYAML's own safe loader),
    if small enough to reach the loader: no file reaches it unchecked.
    """
    loaders = [_LOADER] + ([yaml.SafeLoader] if _LOADER is not yaml.SafeLoader
                           and len(raw) <= UNKNOWN_BYTES else [])
    for loader in loaders:
        try:
            doc = yaml.load(raw.decode("utf-8"), Loader=loader)
        except Exception:  # any parse problem: the loader reports it in its own words
            continue
        return doc if isinstance(doc, dict) else None
    return None


def refuse_scenario_file(doc: dict, where: str) -> None:
    """A scenario uploaded in place of a demonstration."""
    keys = {str(key) for key in doc}
    if "format" not in keys and keys & SCENARIO_KEYS:
        raise UploadError(f"{where}: this is a scenario file, not a demonstration (record "
                          f"one in the Demonstrate tab, or with learch-nav demo)")


def allowed_scenario_path(value: Any, data_dir: Path) -> Path | None:
    """The file ``scenario_path`` names if it is inside the bundled scenarios' folder or the
    data folder (symbolic links resolved), else ``None``."""
    if not isinstance(value, str) or not value or len(value) > MAX_PATH_CHARS or "\0" in value:
        return None
    try:
        path = Path(value).resolve()
        folders = [bundled_dir().resolve(), Path(data_dir).resolve()]
        inside = any(path.is_relative_to(folder) for folder in folders)
        return path if inside and path.is_file() else None
    except (OSError, ValueError, RuntimeError):
        return None


def path_refusal(where: str) -> UploadError:
    """The one message for every ``scenario_path`` an upload may not use."""
    return UploadError(f"{where}: scenario_path: refused (an uploaded demonstration may name a "
                   f"bundled scenario or a scenario file in the app's data folder)")


def max_bytes(scenario: Scenario | None) -> int:
    """The largest demonstration file of ``scenario`` (``None``: not known)."""
    return UNKNOWN_BYTES if scenario is None else FIELD_BYTES + scenario.horizon


def check_size(size: int, where: str, scenario: Scenario | None) -> None:
    """No more bytes than :func:`max_bytes`."""
    limit = max_bytes(scenario)
    if size > limit:
        of = "" if scenario is None else f" of scenario {scenario.name!r}"
        raise UploadError(f"{where}: file too large for a demonstration{of} ({size} bytes, "
                          f"at most {limit})")


def command_count(doc: dict) -> int | None:
    """The number of command letters in ``commands`` (``None`` if it is not a string)."""
    letters = doc.get("commands")
    return len(letters) if isinstance(letters, str) else None


def check_length(doc: dict, where: str, scenario: Scenario) -> None:
    """At most ``scenario.horizon`` commands."""
    count = command_count(doc)
    if count is not None and count > scenario.horizon:
        raise UploadError(f"{where}: commands: {count} commands, more than the horizon of "
                          f"scenario {scenario.name!r} ({scenario.horizon} ticks)")
