"""Demonstrations: who drove the robot through which scenario, command by command (DESIGN §4).

A :class:`Demonstration` holds enough to replay every world exactly: the scenario (its name,
source and content hash), the start cell and the commands from tick 0. A ``correction`` also
holds the commands the learned policy took before the person took over; ``instances_from``
says where the demonstrated stretch begins, and only that stretch makes training instances.

Files (docs/demonstrations.md): one YAML (or JSON) mapping per demonstration, written
atomically (a temporary file in the same folder, fsync, ``os.replace``), with the fields, in
this order::

    format: "learch-nav-demonstration"   # fixed
    version: 1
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

Loading resolves the scenario (a given mapping, the recorded path, or the bundled name),
refuses an edited scenario (hash mismatch), replays every command through
:func:`learch.core.world.step` and compares the final state. Every problem raises
:class:`DemonstrationError` with one line naming the file and the field.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import json
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from learch.core.errors import UserError
from learch.core.fields import FieldReader
from learch.core.fileio import write_atomic
from learch.core.scenario import Scenario, ScenarioError, bundled_dir, bundled_names, load_scenario
from learch.core.world import (
    COMMAND_LETTER,
    COMMANDS,
    LETTERS,
    Position,
    World,
    initial_world,
    rollout,
    step,
    valid_commands,
)

SOURCES = ("human", "expert", "correction")
"""Kinds of source; an expert's source is written ``expert:<style>``."""


@dataclasses.dataclass(frozen=True, eq=False)
class Demonstration:
    """One demonstrated episode (or, for a correction, the episode up to the hand-back)."""

    scenario: Scenario
    start: Position
    commands: tuple[str, ...]
    """The robot's commands from tick 0, one per tick."""
    source: str = "human"
    """``human``, ``expert:<style>`` or ``correction``."""
    seed: int | None = None
    """The seed that chose the start and the demonstrator's noise, if any."""
    created: str = ""
    """When it was made, ISO 8601 in UTC."""
    instances_from: int = 0
    """Index of the first command that was demonstrated (0 except for corrections)."""

    def __post_init__(self):
        for i, command in enumerate(self.commands):
            if command not in COMMANDS:
                raise ValueError(f"commands[{i}]: unknown command {command!r}")
        if not 0 <= self.instances_from <= len(self.commands):
            raise ValueError(
                f"instances_from={self.instances_from} outside 0..{len(self.commands)}"
            )

    def __len__(self) -> int:
        return len(self.commands)

    def worlds(self) -> list[World]:
        """Every world of the episode, ``len(commands) + 1`` of them, replayed exactly."""
        return rollout(initial_world(self.scenario, self.start), self.commands)

    @property
    def demonstrated_commands(self) -> tuple[str, ...]:
        return self.commands[self.instances_from:]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Demonstration):
            return NotImplemented
        return (
            self.scenario.content_hash == other.scenario.content_hash
            and self.scenario.name == other.scenario.name
            and self.start == other.start
            and self.commands == other.commands
            and self.source == other.source
            and self.seed == other.seed
            and self.created == other.created
            and self.instances_from == other.instances_from
        )

    __hash__ = None  # type: ignore[assignment]


def now_iso() -> str:
    return _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()


# --------------------------------------------------------------------------------------------
# Files

FORMAT = "learch-nav-demonstration"
VERSION = 1
FIELDS = (
    "format", "version", "scenario", "scenario_path", "scenario_hash", "start", "seed", "source",
    "created", "instances_from", "commands", "ticks", "final",
)
"""Every field of a demonstration file, in the order they are written."""
SUFFIXES = (".yaml", ".yml", ".json")

ScenarioLookup = Mapping[str, Scenario] | Iterable[Scenario] | None


class DemonstrationError(UserError):
    """A demonstration file that cannot be used; one line naming the file and the field."""


def _fail(where: str, field: str | None, message: str) -> DemonstrationError:
    return DemonstrationError(f"{where}: {field}: {message}" if field else f"{where}: {message}")


def _is_bundled(scenario: Scenario) -> bool:
    try:
        return Path(scenario.source).resolve().parent == bundled_dir().resolve()
    except (OSError, ValueError):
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


def _parse(raw: bytes, where: str) -> Any:
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise _fail(where, None, "not a text file (expected YAML or JSON)") from None
    ends_cleanly = text.endswith("\n")
    try:
        return yaml.safe_load(text), ends_cleanly
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        last_line = text.count("\n") + (0 if ends_cleanly else 1)
        at = f" at line {line}" if line is not None else ""
        if not ends_cleanly and line is not None and line >= last_line:
            raise _fail(where, None, f"file is truncated or not valid YAML{at}") from None
        problem = getattr(error, "problem", None) or "invalid syntax"
        raise _fail(where, None, f"not valid YAML or JSON{at}: {problem}") from None


def loads(data: bytes | str, name: str = "<upload>",
          scenarios: ScenarioLookup = None) -> Demonstration:
    """Parse, resolve, replay and check a demonstration file's bytes; ``name`` names it in
    error messages."""
    raw = data.encode("utf-8") if isinstance(data, str) else data
    doc, ends_cleanly = _parse(raw, name)
    return demonstration_from_dict(doc, name=name, scenarios=scenarios, _ends_cleanly=ends_cleanly)


def _lookup(scenarios: ScenarioLookup) -> dict[str, Scenario]:
    if scenarios is None:
        return {}
    if isinstance(scenarios, Mapping):
        return dict(scenarios)
    return {scenario.name: scenario for scenario in scenarios}


class _Check(FieldReader):
    """Field checks for one file."""

    error = DemonstrationError


def demonstration_from_dict(doc: Any, name: str = "<upload>", scenarios: ScenarioLookup = None,
                            _cache: dict | None = None,
                            _ends_cleanly: bool = True) -> Demonstration:
    """The :class:`Demonstration` of a file's mapping, after every check of :func:`loads`."""
    check = _Check(name)
    if not isinstance(doc, dict):
        if doc is None:
            raise check.fail(None, "empty file (expected a demonstration mapping)")
        raise check.fail(None, "not a demonstration (expected a YAML/JSON mapping at the top)")
    unknown = sorted(set(map(str, doc)) - set(FIELDS))
    if unknown:
        raise check.fail(unknown[0], f"unknown field (fields: {', '.join(FIELDS)})")
    missing = [field for field in FIELDS if field not in doc]
    if missing:
        first = FIELDS.index(missing[0])
        if missing == list(FIELDS[first:]) and (len(missing) > 1 or not _ends_cleanly):
            raise check.fail(None, f"file is truncated: it ends before field '{missing[0]}'")
        raise check.fail(missing[0], "missing")
    if doc["format"] != FORMAT:
        raise check.fail("format", f"expected {FORMAT!r}, got {doc['format']!r}")
    version = check.integer(doc["version"], "version")
    if version != VERSION:
        raise check.fail("version", f"unsupported version {version} (this learch-nav reads {VERSION})")

    scenario_name = check.string(doc["scenario"], "scenario")
    recorded_path = doc["scenario_path"]
    if recorded_path is not None:
        recorded_path = check.string(recorded_path, "scenario_path")
    recorded_hash = check.string(doc["scenario_hash"], "scenario_hash")
    start = check.cell(doc["start"], "start")
    seed = doc["seed"]
    if seed is not None:
        seed = check.integer(seed, "seed")
    source = check.string(doc["source"], "source")
    if source not in ("human", "correction") and not re.fullmatch(r"expert:[\w.-]+", source):
        raise check.fail("source", f"expected human, expert:<style> or correction, got {source!r}")
    created = check.string(doc["created"], "created")
    try:
        _dt.datetime.fromisoformat(created)
    except ValueError:
        raise check.fail("created", f"not an ISO 8601 time: {created!r}") from None
    letters = doc["commands"]
    if letters is None:
        letters = ""
    if not isinstance(letters, str):
        raise check.fail("commands", f"expected a string of command letters, got {letters!r}")
    commands = []
    for tick, letter in enumerate(letters):
        if letter not in LETTERS:
            raise check.fail(
                "commands", f"bad command letter {letter!r} at tick {tick} (use U, L, S, R, D)"
            )
        commands.append(LETTERS[letter])
    ticks = check.integer(doc["ticks"], "ticks", minimum=0)
    if ticks != len(commands):
        raise check.fail("ticks", f"{ticks} recorded but commands has {len(commands)} letters")
    instances_from = check.integer(doc["instances_from"], "instances_from", minimum=0)
    if instances_from > ticks:
        raise check.fail("instances_from", f"{instances_from} is beyond the {ticks} commands")
    final = doc["final"]
    if not isinstance(final, dict) or set(final) != {"robot", "waypoint_index", "collisions"}:
        raise check.fail("final", "expected {robot: [x, y], waypoint_index: k, collisions: c}")
    final_robot = check.cell(final["robot"], "final.robot")
    final_index = check.integer(final["waypoint_index"], "final.waypoint_index", minimum=0)
    final_collisions = check.integer(final["collisions"], "final.collisions", minimum=0)

    scenario = _resolve_scenario(check, scenario_name, recorded_path, _lookup(scenarios), _cache)
    if scenario.content_hash != recorded_hash:
        raise check.fail(
            "scenario_hash",
            f"scenario {scenario_name!r} ({scenario.source}) has changed since this "
            f"demonstration was recorded (sha256 {recorded_hash[:12]} recorded, "
            f"{scenario.content_hash[:12]} now)",
        )
    try:
        world = initial_world(scenario, start)
    except UserError as error:
        raise check.fail("start", str(error)) from None
    for tick, command in enumerate(commands):
        if command not in valid_commands(world):
            raise check.fail(
                "commands",
                f"invalid command {command!r} at tick {tick} (robot at [{world.robot[0]}, "
                f"{world.robot[1]}]; valid: {', '.join(valid_commands(world))})",
            )
        world = step(world, command)
    replayed = (world.robot, world.waypoint_index, world.collisions)
    if replayed != (final_robot, final_index, final_collisions):
        raise check.fail(
            "final",
            f"replay ends with robot [{world.robot[0]}, {world.robot[1]}], waypoint_index "
            f"{world.waypoint_index}, collisions {world.collisions}; the file says robot "
            f"[{final_robot[0]}, {final_robot[1]}], waypoint_index {final_index}, "
            f"collisions {final_collisions}",
        )
    return Demonstration(
        scenario=scenario,
        start=start,
        commands=tuple(commands),
        source=source,
        seed=seed,
        created=created,
        instances_from=instances_from,
    )


def _resolve_scenario(check: _Check, name: str, path: str | None,
                      given: dict[str, Scenario], cache: dict | None) -> Scenario:
    """A given scenario by name, else the recorded file, else the bundled scenario."""
    if name in given:
        return given[name]
    if path is not None and Path(path).is_file():
        key, field = path, "scenario_path"
    elif name in bundled_names():
        key, field = name, "scenario"
    elif path is not None:
        raise check.fail(
            "scenario_path", f"no such file {path!r} (and {name!r} is not a bundled scenario)"
        )
    else:
        raise check.fail(
            "scenario",
            f"unknown scenario {name!r} (not bundled, no scenario_path; "
            f"bundled: {', '.join(bundled_names())})",
        )
    if cache is not None and key in cache:
        return cache[key]
    try:
        scenario = load_scenario(key)
    except ScenarioError as error:
        raise check.fail(field, f"cannot load scenario: {error}") from None
    if cache is not None:
        cache[key] = scenario
    return scenario


def load_demonstration(path: str | Path, scenarios: ScenarioLookup = None,
                       _cache: dict | None = None) -> Demonstration:
    """Load, replay and check one demonstration file (see the module docstring)."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as error:
        raise _fail(str(path), None, f"cannot read file: {error.strerror}") from None
    doc, ends_cleanly = _parse(raw, str(path))
    return demonstration_from_dict(
        doc, name=str(path), scenarios=scenarios, _cache=_cache, _ends_cleanly=ends_cleanly
    )


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.]+", "-", text).strip("-.") or "x"


def demonstration_filename(demo: Demonstration, data: bytes, fmt: str = "yaml") -> str:
    """``<scenario>-<source>-<created, compact>-<first 8 hex of the file's sha256>.<fmt>``."""
    try:
        created = _dt.datetime.fromisoformat(demo.created).astimezone(_dt.timezone.utc)
        stamp = created.strftime("%Y%m%dT%H%M%SZ")
    except ValueError:
        stamp = "undated"
    digest = hashlib.sha256(data).hexdigest()[:8]
    return f"{_slug(demo.scenario.name)}-{_slug(demo.source)}-{stamp}-{digest}.{fmt}"


def save_demonstration(demo: Demonstration, folder: str | Path, fmt: str = "yaml") -> Path:
    """Write ``demo`` atomically as a new file in ``folder`` (created if needed); its path.

    A demonstration without a ``created`` time is stamped now.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise _fail(str(folder), None, "not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise _fail(str(folder), None, f"cannot create folder: {error.strerror}") from None
    if not demo.created:
        demo = dataclasses.replace(demo, created=now_iso())
    data = dumps(demo, fmt)
    name = demonstration_filename(demo, data, fmt)
    path = folder / name
    number = 2
    while path.exists():  # the same demonstration saved twice in one second
        path = folder / name.replace(f".{fmt}", f"-{number}.{fmt}")
        number += 1
    try:
        write_atomic(path, data)
    except OSError as error:
        raise _fail(str(path), None, f"cannot write file: {error.strerror}") from None
    return path


def demonstration_files(folder: str | Path) -> list[Path]:
    """The demonstration files of ``folder`` (``*.yaml``, ``*.yml``, ``*.json``; not hidden
    or temporary files), sorted by name."""
    folder = Path(folder)
    return sorted(
        p for p in folder.iterdir()
        if p.is_file() and p.suffix in SUFFIXES and not p.name.startswith(".")
    )


def load_folder(folder: str | Path,
                scenarios: ScenarioLookup = None) -> tuple[list[Demonstration], list[str]]:
    """Every good demonstration in ``folder`` and one warning line per file skipped.

    A missing folder holds no demonstrations; a path that is not a folder is an error.
    """
    folder = Path(folder)
    if not folder.exists():
        return [], []
    if not folder.is_dir():
        raise _fail(str(folder), None, "not a folder")
    demos, warnings = [], []
    cache: dict = {}
    for path in demonstration_files(folder):
        try:
            demos.append(load_demonstration(path, scenarios=scenarios, _cache=cache))
        except DemonstrationError as error:
            warnings.append(f"skipped {error}")
    return demos, warnings
