"""What the app checks in a demonstration file before the loader replays it (docs/design.md §4, §6).

The loader (:mod:`learch.demos.files`) replays every command of a file, and resolves the
scenario it names, by bundled name or by the path recorded in ``scenario_path``. An uploaded
file comes from anyone who can reach the page, so before any of that the app reads the file
**once, with the loader's own parser** (:func:`read`), and every gate below works on that one
value, which the loader then checks and replays without parsing again. A file the parser
cannot read is refused with the parser's words: no gate is ever skipped because another
reading of the file failed (two YAML readers disagreeing about a value such as ``=`` or the
date ``2024-02-30`` once let a file past the ``scenario_path`` gate). The gates refuse:

* a scenario file (it has a ``map``, no ``format``): said in so many words;
* a ``scenario_path`` that is not a file in the bundled scenarios' folder or in the data
  folder: one message, the same whatever the path names (whether it exists, what is in it);
  the loader itself refuses such a path too, whoever calls it (its default);
* more commands than the scenario's ``horizon``: no episode is longer, and the replay of an
  endless one took gigabytes. Saved files are held to the same limit at start;
* more bytes than a demonstration can need (:func:`max_bytes`: its fields and one letter per
  tick of the horizon, with room to spare; :data:`UNKNOWN_BYTES` while the scenario is not
  known).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from learch_app.errors import UploadError
from learch.core.errors import UserError
from learch.core.scenario import Scenario, bundled_dir
from learch.demos import files as demos_io

SCENARIO_KEYS = frozenset({"map", "waypoints", "agents", "robot", "starts", "horizon",
                           "open_edges"})
"""Top-level keys of a scenario file that a demonstration never has."""
MAX_PATH_CHARS = 1024
FIELD_BYTES = 4096
"""Room for a demonstration file's fields besides its command letters (a long
``scenario_path``, JSON indentation)."""
UNKNOWN_BYTES = 65_536
"""At most this much reaches the loader while the file's scenario is not known."""


def read(raw: bytes, where: str) -> tuple[Any, bool]:
    """The file's value as the loader reads it (:func:`learch.demos.files.read_document`) and
    whether it ends cleanly; a file the loader's parser refuses is refused here, in its words."""
    try:
        return demos_io.read_document(raw, where)
    except UserError as error:
        raise UploadError(str(error)) from None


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
