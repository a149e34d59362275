"""Reading a demonstration file's mapping back: every check, in file order (docs/design.md §4).

Resolves the scenario (a given mapping, the recorded path, or the bundled name), refuses an
edited scenario (hash mismatch), refuses more commands than the scenario's horizon (an episode
ends at the last waypoint or at the horizon), replays every command through
:func:`learch.core.world.step` and compares the final state. Every problem raises
:class:`DemonstrationError` with one line naming the file and the field. A recorded
``scenario_path`` is followed only into given folders (``scenario_folders``, default none: the
bundled scenarios and those the caller gives), with one neutral refusal outside them, for a
missing file and for one that does not load; :data:`ANYWHERE` (a person's own command line)
follows it anywhere. The format itself is
described in :mod:`learch.demos.files`.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from learch.core import limits
from learch.core.errors import UserError, short
from learch.core.fields import FieldReader
from learch.core.scenario import (
    Scenario,
    ScenarioError,
    bundled_dir,
    bundled_names,
    is_file,
    load_scenario,
    path_problem,
)
from learch.core.world import LETTERS, Position, initial_world, step, valid_commands
from learch.demos.record import Demonstration

FORMAT = "learch-nav-demonstration"
VERSION = 2
FIELDS_V1 = (
    "format", "version", "scenario", "scenario_path", "scenario_hash", "start", "seed", "source",
    "created", "instances_from", "commands", "ticks", "final",
)
"""The fields of a version-1 file (still read: the teacher fields then take their defaults)."""
FIELDS = FIELDS_V1 + ("handback", "teacher_ticks", "takeover_reason", "label", "outcome")
"""Every field of a demonstration file, in the order they are written (version 2)."""
FIELDS_OF_VERSION = {1: FIELDS_V1, 2: FIELDS}

TAKEOVER_REASONS = ("chosen", "asked")
"""Why a correction started: the person chose to take over, or the robot asked for help
(``asked:<help reason>``, the reason the robot gave)."""
OUTCOMES = ("success", "failure", "unfinished")
"""How the recorded episode ends: the last waypoint reached, the horizon reached without it, or
neither (stopped earlier: a correction handed back, a person who finished before the end)."""
LABELS = ("good", "bad", "review")
"""A person's label on a saved demonstration (``null``: none)."""

ScenarioLookup = Mapping[str, Scenario] | Iterable[Scenario] | None
"""Scenarios a caller gives for resolving files: by name, or a collection named by their own."""


class _Anywhere:
    """The :data:`ANYWHERE` sentinel."""

    def __repr__(self) -> str:
        return "ANYWHERE"


ANYWHERE = _Anywhere()
"""``scenario_folders=ANYWHERE``: a recorded ``scenario_path`` may lead anywhere. Only for files
a person names on their own command line (``train --demos``); never the default."""

ScenarioFolders = Iterable[str | Path] | _Anywhere
"""Where a recorded ``scenario_path`` may lead: only into these folders or the bundled one. The
default everywhere is ``()``: bundled scenarios and those the caller gives, nothing else, so no
caller can forget the restriction (an upload naming a server file is refused whoever loads it);
:data:`ANYWHERE` opts out."""

REFUSED_PATH = ("not a scenario this loader may read (only bundled scenarios and those in its "
                "scenario folders)")
"""The one answer for a ``scenario_path`` outside the allowed folders: it tells nothing about
the file there."""


class DemonstrationError(UserError):
    """A demonstration file that cannot be used; one line naming the file and the field."""


def fail(where: str, field: str | None, message: str) -> DemonstrationError:
    """The one-line error ``<where>: <field>: <message>`` (no field: ``<where>: <message>``)."""
    return DemonstrationError(f"{where}: {field}: {message}" if field else f"{where}: {message}")


def _lookup(scenarios: ScenarioLookup) -> dict[str, Scenario]:
    if scenarios is None:
        return {}
    if isinstance(scenarios, Mapping):
        return dict(scenarios)
    return {scenario.name: scenario for scenario in scenarios}


class _Check(FieldReader):
    """Field checks for one file."""

    error = DemonstrationError


@dataclasses.dataclass(frozen=True)
class _Record:
    """A demonstration file's fields, each checked on its own (not yet against the scenario)."""

    scenario_name: str
    scenario_path: str | None
    scenario_hash: str
    start: Position
    seed: int | None
    source: str
    created: str
    commands: tuple[str, ...]
    instances_from: int
    final: tuple[Position, int, int]
    """Robot, waypoint index and collisions the file says the replay ends with."""
    handback: int | None = None
    takeover_reason: str | None = None
    outcome: str | None = None
    """The outcome the file says the replay has (``None``: a version-1 file, not recorded)."""
    label: str | None = None


def demonstration_from_dict(doc: Any, name: str = "<upload>", scenarios: ScenarioLookup = None,
                            _cache: dict | None = None, _ends_cleanly: bool = True,
                            scenario_folders: ScenarioFolders = ()) -> Demonstration:
    """The :class:`Demonstration` of a file's mapping, after every check of :func:`loads`."""
    check = _Check(name)
    _check_layout(check, doc, _ends_cleanly)
    record = _read_record(check, doc)
    path = record.scenario_path
    restricted = scenario_folders is not ANYWHERE
    if path is not None and restricted and not _inside(path, scenario_folders):
        path = None if record.scenario_name in bundled_names() else _REFUSED
    scenario = _resolve_scenario(check, record.scenario_name, path, _lookup(scenarios), _cache,
                                 restricted)
    _check_hash(check, scenario, record)
    _check_length(check, scenario, record)
    _replay(check, scenario, record)
    return Demonstration(
        scenario=scenario,
        start=record.start,
        commands=record.commands,
        source=record.source,
        seed=record.seed,
        created=record.created,
        instances_from=record.instances_from,
        handback=record.handback,
        takeover_reason=record.takeover_reason,
        label=record.label,
    )


def _check_layout(check: _Check, doc: Any, ends_cleanly: bool) -> None:
    """A mapping with exactly :data:`FIELDS`, of this format and version."""
    if not isinstance(doc, dict):
        if doc is None:
            raise check.fail(None, "empty file (expected a demonstration mapping)")
        raise check.fail(None, "not a demonstration (expected a YAML/JSON mapping at the top)")
    raw_version = doc.get("version")
    fields = FIELDS_OF_VERSION.get(raw_version if type(raw_version) is int else None, FIELDS)
    unknown = sorted(set(map(str, doc)) - set(fields))
    if unknown:
        field = unknown[0] if len(unknown[0]) <= 40 and unknown[0].isprintable() else short(unknown[0], 40)
        raise check.fail(field, f"unknown field (fields: {', '.join(fields)})")
    missing = [field for field in fields if field not in doc]
    if missing:
        first = fields.index(missing[0])
        if missing == list(fields[first:]) and (len(missing) > 1 or not ends_cleanly):
            raise check.fail(None, f"file is truncated: it ends before field '{missing[0]}'")
        raise check.fail(missing[0], "missing")
    if not ends_cleanly and doc[fields[-1]] is None:  # never null: the file was cut in it
        raise check.fail(None, f"file is truncated: it ends in field '{fields[-1]}'")
    if doc["format"] != FORMAT:
        raise check.fail("format", f"expected {FORMAT!r}, got {short(doc['format'])}")
    version = check.integer(doc["version"], "version")
    if version not in FIELDS_OF_VERSION:
        raise check.fail("version", f"unsupported version {version} (this learch-nav reads "
                                    f"{', '.join(map(str, FIELDS_OF_VERSION))})")


def _read_record(check: _Check, doc: dict) -> _Record:
    """Every field after ``version``, in file order, each checked for its type and form."""
    scenario_name = check.string(doc["scenario"], "scenario", max_length=limits.MAX_NAME)
    recorded_path = doc["scenario_path"]
    if recorded_path is not None:
        recorded_path = check.string(recorded_path, "scenario_path")
        problem = path_problem(recorded_path)
        if problem is not None:
            raise check.fail("scenario_path", problem)
    recorded_hash = check.string(doc["scenario_hash"], "scenario_hash")
    start = check.cell(doc["start"], "start")
    seed = doc["seed"]
    if seed is not None:
        seed = check.integer(seed, "seed")
    source = check.string(doc["source"], "source")
    if source not in ("human", "correction") and not re.fullmatch(r"expert:[\w.-]+", source):
        raise check.fail("source", f"expected human, expert:<style> or correction, got {short(source)}")
    created = check.string(doc["created"], "created")
    if utc_time(created) is None:
        raise check.fail("created", f"not an ISO 8601 time: {short(created)}")
    commands = _read_commands(check, doc["commands"])
    ticks = check.integer(doc["ticks"], "ticks", minimum=0)
    if ticks != len(commands):
        raise check.fail("ticks", f"{ticks} recorded but commands has {len(commands)} letters")
    instances_from = check.integer(doc["instances_from"], "instances_from", minimum=0)
    if instances_from > ticks:
        raise check.fail("instances_from", f"{instances_from} is beyond the {ticks} commands")
    record = _Record(
        scenario_name=scenario_name, scenario_path=recorded_path, scenario_hash=recorded_hash,
        start=start, seed=seed, source=source, created=created, commands=commands,
        instances_from=instances_from, final=_read_final(check, doc["final"]),
    )
    if doc["version"] == 1:
        return record
    return dataclasses.replace(record, **_read_teacher(check, doc, record))


def _read_teacher(check: _Check, doc: dict, record: _Record) -> dict[str, Any]:
    """The version-2 fields: who drove which ticks, why a correction started, how the episode
    ends, the person's label."""
    ticks = len(record.commands)
    handback = doc["handback"]
    if handback is not None:
        handback = check.integer(handback, "handback", minimum=record.instances_from)
        if handback > ticks:
            raise check.fail("handback", f"{handback} is beyond the {ticks} commands")
    driven = (ticks if handback is None else handback) - record.instances_from
    teacher_ticks = check.integer(doc["teacher_ticks"], "teacher_ticks", minimum=0)
    if teacher_ticks != driven:
        raise check.fail("teacher_ticks", f"{teacher_ticks} recorded but the teacher drove "
                                          f"ticks {record.instances_from}..{record.instances_from + driven}"
                                          f" ({driven})")
    reason = doc["takeover_reason"]
    if reason is not None:
        reason = check.string(reason, "takeover_reason", max_length=limits.MAX_NAME)
        if reason.split(":", 1)[0] not in TAKEOVER_REASONS or reason == "asked:":
            raise check.fail("takeover_reason", f"expected chosen or asked:<reason>, got {short(reason)}")
    outcome = check.string(doc["outcome"], "outcome")
    if outcome not in OUTCOMES:
        raise check.fail("outcome", f"expected one of {', '.join(OUTCOMES)}, got {short(outcome)}")
    label = doc["label"]
    if label is not None:
        label = check.string(label, "label")
        if label not in LABELS:
            raise check.fail("label", f"expected one of {', '.join(LABELS)} or null, got {short(label)}")
    return {"handback": handback, "takeover_reason": reason, "outcome": outcome, "label": label}


def episode_outcome(world) -> str:
    """The :data:`OUTCOMES` word of an episode that ends in ``world``."""
    if world.done:
        return "success"
    return "failure" if world.timed_out else "unfinished"


def utc_time(text: str) -> _dt.datetime | None:
    """``text`` as an ISO 8601 time in UTC (as the file name shows it), or ``None``."""
    try:
        return _dt.datetime.fromisoformat(text).astimezone(_dt.timezone.utc)
    except (ValueError, OverflowError, OSError):  # not a time; beyond year 1..9999 in UTC
        return None


def _read_commands(check: _Check, letters: Any) -> tuple[str, ...]:
    """The ``commands`` field: one letter per tick (an empty field is no commands), no more
    than the longest horizon of any scenario before the scenario is known."""
    if letters is None:
        letters = ""
    if not isinstance(letters, str):
        raise check.fail("commands", f"expected a string of command letters, got {short(letters)}")
    if len(letters) > limits.MAX_HORIZON:
        raise check.fail("commands", f"{len(letters):,} commands, more than any scenario's "
                                     f"horizon allows (at most {limits.MAX_HORIZON:,})")
    commands = []
    for tick, letter in enumerate(letters):
        if letter not in LETTERS:
            raise check.fail(
                "commands", f"bad command letter {letter!r} at tick {tick} (use U, L, S, R, D)"
            )
        commands.append(LETTERS[letter])
    return tuple(commands)


def _read_final(check: _Check, final: Any) -> tuple[Position, int, int]:
    """The ``final`` replay check: robot cell, waypoint index, collisions."""
    if not isinstance(final, dict) or set(final) != {"robot", "waypoint_index", "collisions"}:
        raise check.fail("final", "expected {robot: [x, y], waypoint_index: k, collisions: c}")
    return (
        check.cell(final["robot"], "final.robot"),
        check.integer(final["waypoint_index"], "final.waypoint_index", minimum=0),
        check.integer(final["collisions"], "final.collisions", minimum=0),
    )


def _check_hash(check: _Check, scenario: Scenario, record: _Record) -> None:
    """The scenario is the one the demonstration was recorded on."""
    if scenario.content_hash != record.scenario_hash:
        raise check.fail(
            "scenario_hash",
            f"scenario {short(record.scenario_name)} ({scenario.source}) has changed since this "
            f"demonstration was recorded (sha256 {record.scenario_hash[:12]} recorded, "
            f"{scenario.content_hash[:12]} now)",
        )


def _check_length(check: _Check, scenario: Scenario, record: _Record) -> None:
    """No more commands than the scenario's horizon: its episodes end there at the latest."""
    if len(record.commands) > scenario.horizon:
        raise check.fail(
            "commands",
            f"{len(record.commands):,} commands, more than the horizon of scenario "
            f"{short(scenario.name)} ({scenario.horizon:,} ticks)",
        )


def _replay(check: _Check, scenario: Scenario, record: _Record) -> None:
    """Every command is valid where it is taken, and the replay ends as the file says."""
    try:
        world = initial_world(scenario, record.start)
    except UserError as error:
        raise check.fail("start", str(error)) from None
    for tick, command in enumerate(record.commands):
        if command not in valid_commands(world):
            raise check.fail(
                "commands",
                f"invalid command {command!r} at tick {tick} (robot at [{world.robot[0]}, "
                f"{world.robot[1]}]; valid: {', '.join(valid_commands(world))})",
            )
        world = step(world, command)
    final_robot, final_index, final_collisions = record.final
    if (world.robot, world.waypoint_index, world.collisions) != record.final:
        raise check.fail(
            "final",
            f"replay ends with robot [{world.robot[0]}, {world.robot[1]}], waypoint_index "
            f"{world.waypoint_index}, collisions {world.collisions}; the file says robot "
            f"[{final_robot[0]}, {final_robot[1]}], waypoint_index {final_index}, "
            f"collisions {final_collisions}",
        )
    if record.outcome is not None and record.outcome != episode_outcome(world):
        raise check.fail("outcome", f"the file says {record.outcome}, the replay ends in "
                                    f"{episode_outcome(world)}")


_REFUSED = "\0refused"
"""Stands for a recorded path outside the allowed folders (no real path holds a NUL)."""


def _inside(path: str, folders: Iterable[str | Path]) -> bool:
    """Whether ``path`` (no ``..``; symbolic links followed) lies inside one of ``folders`` or
    the bundled folder."""
    if ".." in Path(path).parts:
        return False
    try:
        real = Path(path).resolve()
        bases = [Path(folder).resolve() for folder in (*folders, bundled_dir())]
    except (OSError, RuntimeError, ValueError):
        return False
    return any(real != base and real.is_relative_to(base) for base in bases)


def _resolve_scenario(check: _Check, name: str, path: str | None, given: dict[str, Scenario],
                      cache: dict | None, restricted: bool = True) -> Scenario:
    """A given scenario by name, else the recorded file, else the bundled scenario. Restricted
    (the default), a missing file, a refused one and one that does not load read the same: the
    answer tells nothing about what is at the path."""
    if name in given:
        return given[name]
    if path == _REFUSED:
        raise check.fail("scenario_path", REFUSED_PATH)
    if path is not None and is_file(Path(path)):
        key, field = path, "scenario_path"
    elif name in bundled_names():
        key, field = name, "scenario"
    elif path is not None and restricted:
        raise check.fail("scenario_path", REFUSED_PATH)
    elif path is not None:
        raise check.fail(
            "scenario_path",
            f"no such file {short(path)} (and {short(name)} is not a bundled scenario)",
        )
    else:
        raise check.fail(
            "scenario",
            f"unknown scenario {short(name)} (not bundled, no scenario_path; "
            f"bundled: {', '.join(bundled_names())})",
        )
    if cache is not None and key in cache:
        return cache[key]
    try:
        scenario = load_scenario(key)
    except ScenarioError as error:
        if restricted and field == "scenario_path":
            raise check.fail(field, REFUSED_PATH) from None
        raise check.fail(field, f"cannot load scenario: {error}") from None
    if cache is not None:
        cache[key] = scenario
    return scenario
