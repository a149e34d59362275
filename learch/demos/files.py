"""Demonstration files: one per demonstration, written atomically, checked on load (docs/design.md §4).

The record itself is :class:`learch.demos.record.Demonstration`. Files
(docs/demonstrations.md): one YAML (or JSON) mapping per demonstration, written atomically (a
temporary file in the same folder, fsync, ``os.replace``), with the fields, in this order::

    format: "learch-nav-demonstration"   # fixed
    version: 2
    scenario: "complex"                  # the scenario's name
    scenario_path: null                  # absolute path of a scenario file that is not bundled
    scenario_hash: "9f2c..."             # sha256 of the scenario file (Scenario.content_hash)
    start: [1, 1]                        # robot start [x, y]
    seed: 1                              # seed of the start and the noise, or null
    source: "expert:smooth"              # human, expert:<style> or correction
    created: "2026-01-02T03:04:05+00:00" # ISO 8601, UTC
    instances_from: 0                    # first demonstrated command (corrections)
    commands: "UURRRRS"                  # one letter per tick: U L S R D
    ticks: 7                             # replay check: number of commands
    final: {robot: [3, 14], waypoint_index: 6, collisions: 0}   # replay check
    handback: null                       # tick the teacher handed back (null: the end)
    teacher_ticks: 7                     # commands the teacher drove (replay check)
    takeover_reason: null                # corrections: chosen, or asked:<the robot's reason>
    label: null                          # good, bad, review or null
    outcome: "success"                   # success, failure (horizon) or unfinished (replay check)

Version 1 files (without the last five fields) still load: the teacher drove every command from
``instances_from`` to the end, no reason, no label.

Loading reads the file with :mod:`learch.core.parsing` (bounded size, nesting and values; no
aliases, tags or duplicate keys), resolves the scenario (a given mapping, the recorded path, or
the bundled name; the recorded path only into ``scenario_folders``, default none, or anywhere
with :data:`ANYWHERE`), refuses an edited
scenario (hash mismatch) and more commands than its horizon, replays every command through
:func:`learch.core.world.step` and compares the final state (:mod:`learch.demos.checks`). Every
problem raises :class:`DemonstrationError` with one line naming the file and the field.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import re
from pathlib import Path
from typing import Any

from learch.core.fileio import os_problem, shown_path, write_atomic
from learch.core.parsing import Malformed, decode, parse_yaml, read_limited
from learch.core.scenario import Scenario, bundled_dir
from learch.core.world import COMMAND_LETTER
from learch.demos.checks import (
    ANYWHERE,
    FIELDS,
    FIELDS_V1,
    LABELS,
    OUTCOMES,
    TAKEOVER_REASONS,
    FORMAT,
    VERSION,
    REFUSED_PATH,
    DemonstrationError,
    ScenarioFolders,
    ScenarioLookup,
    demonstration_from_dict,
    episode_outcome,
    fail,
    utc_time,
)
from learch.demos.record import Demonstration, now_iso

__all__ = [
    "ANYWHERE", "FIELDS", "FIELDS_V1", "FORMAT", "LABELS", "OUTCOMES", "REFUSED_PATH", "SUFFIXES",
    "TAKEOVER_REASONS", "VERSION", "Demonstration",
    "DemonstrationError", "ScenarioFolders",
    "demonstration_filename", "demonstration_files", "demonstration_from_dict",
    "demonstration_to_dict", "dumps", "from_document", "load_demonstration", "load_folder",
    "loads", "now_iso", "read_document",
    "save_demonstration",
]

SUFFIXES = (".yaml", ".yml", ".json")
"""Suffixes of demonstration files."""

logger = logging.getLogger(__name__)


def _is_bundled(scenario: Scenario) -> bool:
    try:
        return Path(scenario.source).resolve().parent == bundled_dir().resolve()
    except (OSError, ValueError) as error:
        logger.debug("scenario source %r taken as not bundled: %s", scenario.source, error)
        return False


def _scenario_path(scenario: Scenario) -> str | None:
    """The path to record: ``None`` for a bundled or in-memory scenario."""
    if _is_bundled(scenario) or not Path(scenario.source).is_file():
        return None
    return str(Path(scenario.source).resolve())


def demonstration_to_dict(demo: Demonstration) -> dict[str, Any]:
    """The file's mapping (plain JSON types), replay checks included."""
    final = demo.worlds()[-1]
    return {
        "format": FORMAT,
        "version": VERSION,
        "scenario": demo.scenario.name,
        "scenario_path": _scenario_path(demo.scenario),
        "scenario_hash": demo.scenario.content_hash,
        "start": [int(demo.start[0]), int(demo.start[1])],
        "seed": None if demo.seed is None else int(demo.seed),
        "source": demo.source,
        "created": demo.created,
        "instances_from": int(demo.instances_from),
        "commands": "".join(COMMAND_LETTER[c] for c in demo.commands),
        "ticks": len(demo.commands),
        "final": {
            "robot": [int(final.robot[0]), int(final.robot[1])],
            "waypoint_index": int(final.waypoint_index),
            "collisions": int(final.collisions),
        },
        "handback": None if demo.handback is None else int(demo.handback),
        "teacher_ticks": int(demo.teacher_ticks),
        "takeover_reason": demo.takeover_reason,
        "label": demo.label,
        "outcome": episode_outcome(final),
    }


def dumps(demo: Demonstration, fmt: str = "yaml") -> bytes:
    """The file's bytes, ``fmt`` ``yaml`` (default) or ``json``."""
    data = demonstration_to_dict(demo)
    if fmt == "json":
        return (json.dumps(data, indent=2) + "\n").encode("utf-8")
    if fmt != "yaml":
        raise ValueError(f"unknown format {fmt!r} (use yaml or json)")
    lines = []
    for key, value in data.items():
        if key == "final":
            robot = value["robot"]
            text = (
                f"{{robot: [{robot[0]}, {robot[1]}], waypoint_index: {value['waypoint_index']}, "
                f"collisions: {value['collisions']}}}"
            )
        else:
            text = json.dumps(value)  # JSON scalars and flat lists are YAML too
        lines.append(f"{key}: {text}\n")
    return "".join(lines).encode("utf-8")


def read_document(raw: bytes | str, where: str) -> tuple[Any, bool]:
    """A file's parsed value and whether its text ends with a newline (a cut file does not):
    the one reading every check of a file works on (:func:`from_document`)."""
    return _parse(raw, where)


def from_document(doc: Any, ends_cleanly: bool, name: str, scenarios: ScenarioLookup = None,
                  scenario_folders: ScenarioFolders = ()) -> Demonstration:
    """The demonstration of a value :func:`read_document` gave, after every check of
    :func:`loads` (the file is not parsed again)."""
    return demonstration_from_dict(doc, name=name, scenarios=scenarios, _ends_cleanly=ends_cleanly,
                                   scenario_folders=scenario_folders)


def _parse(raw: bytes | str, where: str) -> tuple[Any, bool]:
    text = decode(raw, where, DemonstrationError, not_text="not a text file (expected YAML or JSON)")
    ends_cleanly = text.endswith("\n")
    try:
        return parse_yaml(text), ends_cleanly  # JSON is read as YAML
    except Malformed as error:
        last_line = text.count("\n") + (0 if ends_cleanly else 1)
        if not ends_cleanly and error.line is not None and error.line >= last_line:
            raise fail(where, None, f"file is truncated or not valid YAML{error.at}") from None
        raise fail(where, None, f"not valid YAML or JSON{error.at}: {error.problem}") from None


def loads(data: bytes | str, name: str = "<upload>", scenarios: ScenarioLookup = None,
          scenario_folders: ScenarioFolders = ()) -> Demonstration:
    """Parse, resolve, replay and check a demonstration file's bytes; ``name`` names it in
    error messages. A recorded ``scenario_path`` outside ``scenario_folders`` (default: none,
    bundled and given scenarios only) gets one neutral refusal."""
    doc, ends_cleanly = _parse(data, name)
    return demonstration_from_dict(doc, name=name, scenarios=scenarios, _ends_cleanly=ends_cleanly,
                                   scenario_folders=scenario_folders)


def load_demonstration(path: str | Path, scenarios: ScenarioLookup = None,
                       _cache: dict | None = None,
                       scenario_folders: ScenarioFolders = ()) -> Demonstration:
    """Load, replay and check one demonstration file (see the module docstring)."""
    path = Path(path)
    raw = read_limited(path, DemonstrationError)
    doc, ends_cleanly = _parse(raw, str(path))
    return demonstration_from_dict(
        doc, name=str(path), scenarios=scenarios, _cache=_cache, _ends_cleanly=ends_cleanly,
        scenario_folders=scenario_folders,
    )


SLUG = 60
"""Characters of the scenario's name and of the source in a file name: with the rest, a name
of at most 150 bytes (file systems allow 255; a 300-letter ``source`` once made an OSError)."""


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.]+", "-", text).strip("-.")[:SLUG].strip("-.") or "x"


def demonstration_filename(demo: Demonstration, data: bytes, fmt: str = "yaml") -> str:
    """``<scenario>-<source>-<created, compact>-<first 8 hex of the file's sha256>.<fmt>``."""
    created = utc_time(demo.created)
    if created is not None:
        stamp = created.strftime("%Y%m%dT%H%M%SZ")
    else:
        logger.debug("created %r is not an ISO 8601 time: file name marked undated", demo.created)
        stamp = "undated"
    digest = hashlib.sha256(data).hexdigest()[:8]
    return f"{_slug(demo.scenario.name)}-{_slug(demo.source)}-{stamp}-{digest}.{fmt}"


def save_demonstration(demo: Demonstration, folder: str | Path, fmt: str = "yaml") -> Path:
    """Write ``demo`` atomically as a new file in ``folder`` (created if needed); its path.

    A demonstration without a ``created`` time is stamped now.
    """
    folder = Path(folder)
    try:
        if folder.exists() and not folder.is_dir():
            raise fail(str(folder), None, "not a folder")
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise fail(shown_path(folder), None, f"cannot create folder: {os_problem(error)}") \
            from None
    if not demo.created:
        demo = dataclasses.replace(demo, created=now_iso())
    data = dumps(demo, fmt)
    name = demonstration_filename(demo, data, fmt)
    path = folder / name
    number = 2
    try:
        while path.exists():  # the same demonstration saved twice in one second
            path = folder / name.replace(f".{fmt}", f"-{number}.{fmt}")
            number += 1
        write_atomic(path, data)
    except OSError as error:  # a read-only or full disk: the file is absent, nothing half-written
        raise fail(shown_path(path), None, f"cannot write file: {os_problem(error)}") from None
    return path


def demonstration_files(folder: str | Path) -> list[Path]:
    """The demonstration files of ``folder`` (``*.yaml``, ``*.yml``, ``*.json``; not hidden
    or temporary files), sorted by name."""
    folder = Path(folder)
    return sorted(
        p for p in folder.iterdir()
        if p.is_file() and p.suffix.lower() in SUFFIXES and not p.name.startswith(".")
    )


def load_folder(folder: str | Path, scenarios: ScenarioLookup = None,
                scenario_folders: ScenarioFolders = ()) -> tuple[list[Demonstration], list[str]]:
    """Every good demonstration in ``folder`` and one warning line per file skipped.

    A missing folder holds no demonstrations; a path that is not a folder is an error.
    """
    folder = Path(folder)
    if not folder.exists():
        return [], []
    if not folder.is_dir():
        raise fail(str(folder), None, "not a folder")
    demos, warnings = [], []
    cache: dict = {}
    for path in demonstration_files(folder):
        try:
            demos.append(load_demonstration(path, scenarios=scenarios, _cache=cache,
                                            scenario_folders=scenario_folders))
        except DemonstrationError as error:
            warnings.append(f"skipped {error}")
    return demos, warnings
