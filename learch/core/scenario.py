"""Scenario files: YAML worlds with an ASCII map (docs/design.md §1; format in docs/scenarios.md).

:func:`load_scenario` accepts a bundled scenario's name (``complex``) or a path to a YAML file.
Every mistake in a file raises :class:`ScenarioError` with one line that names the file, the
field and what is wrong. The file is read by :mod:`learch.core.parsing` and held to the limits
of :mod:`learch.core.limits`, each checked before the work that grows with it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.resources
from pathlib import Path
from typing import Any

import numpy as np

from learch.core import limits
from learch.core.errors import UserError, short
from learch.core.fields import FieldReader
from learch.core.parsing import Malformed, decode, parse_yaml, read_limited
from learch.core.tracks import check_scripts
from learch.core.world import COMMANDS, DELTAS, LETTERS, Position

EDGES = ("top", "bottom", "left", "right")
MAP_FREE = "."
MAP_OBSTACLE = "#"


class ScenarioError(UserError):
    """A scenario file that cannot be used; the message is one line naming file and field."""


@dataclasses.dataclass(frozen=True)
class ScriptMotion:
    """A fixed string of move letters (``U L S R D``), replayed from tick 0."""

    moves: str
    loop: bool = False
    kind: str = "script"


@dataclasses.dataclass(frozen=True)
class AheadMotion:
    """One cell in ``direction`` every ``period`` ticks (at ticks where ``(tick + phase) %
    period == 0``); waits while the next cell holds an obstacle or another agent, and also the
    robot when ``yields``; with ``respawn`` an agent that would leave the map re-enters on the
    far side."""

    direction: str
    period: int = 1
    phase: int = 0
    yields: bool = False
    respawn: bool = False
    kind: str = "ahead"


@dataclasses.dataclass(frozen=True)
class AgentSpec:
    name: str
    start: Position
    motion: ScriptMotion | AheadMotion


@dataclasses.dataclass(frozen=True, eq=False)
class Scenario:
    """A scenario: static map, robot starts, ordered waypoints, agents, commands, horizon."""

    name: str
    description: str
    obstacles: np.ndarray = dataclasses.field(repr=False)
    """Static obstacles, bool, shape (H, W), indexed [y, x] with y = 0 the bottom row."""
    starts: tuple[Position, ...]
    """Allowed robot starts; the first is the default."""
    waypoints: tuple[Position, ...]
    agents: tuple[AgentSpec, ...]
    commands: tuple[str, ...]
    """The robot's commands, in the order of :data:`learch.core.world.COMMANDS`."""
    open_edges: frozenset[str]
    """Map edges that perception sees as clear space rather than as obstacles."""
    horizon: int
    source: str = dataclasses.field(default="<memory>", repr=False)
    """Where the scenario was loaded from (a path, or ``<memory>``)."""
    content_hash: str = dataclasses.field(default="", repr=False)
    """sha256 of the file's bytes: demonstrations record it to detect an edited scenario."""

    @property
    def width(self) -> int:
        return int(self.obstacles.shape[1])

    @property
    def height(self) -> int:
        return int(self.obstacles.shape[0])

    def in_bounds(self, position: Position) -> bool:
        x, y = position
        height, width = self.obstacles.shape  # not the properties: this is the hot path of step
        return 0 <= x < width and 0 <= y < height

    def is_free(self, position: Position) -> bool:
        """On the map and not a static obstacle."""
        return self.in_bounds(position) and not self.obstacles[position[1], position[0]]

    def far_side(self, position: Position, direction: str) -> Position:
        """Where an agent leaving the map at ``position`` going ``direction`` re-enters."""
        x, y = position
        if direction == "up":
            return (x, 0)
        if direction == "down":
            return (x, self.height - 1)
        if direction == "right":
            return (0, y)
        if direction == "left":
            return (self.width - 1, y)
        return position

    def ascii_rows(self) -> list[str]:
        """The static map as rows of ``.`` and ``#``, top row first."""
        return [
            "".join(MAP_OBSTACLE if self.obstacles[y, x] else MAP_FREE for x in range(self.width))
            for y in range(self.height - 1, -1, -1)
        ]


# --------------------------------------------------------------------------------------------
# Loading

_TOP_KEYS = {
    "name", "description", "map", "robot", "starts", "waypoints", "agents", "commands",
    "open_edges", "horizon",
}
_AGENT_KEYS = {"name", "start", "motion"}
_SCRIPT_KEYS = {"type", "moves", "loop"}
_AHEAD_KEYS = {"type", "direction", "period", "phase", "yields", "respawn"}


def bundled_dir() -> Path:
    """The folder of bundled scenario files (works for editable and regular installs)."""
    return Path(str(importlib.resources.files("static_scenarios")))


def bundled_names() -> list[str]:
    return sorted(p.stem for p in bundled_dir().glob("*.yaml"))


def path_problem(text: str) -> str | None:
    """Why ``text`` cannot be a file path here (too long, a part over 255 characters, a control
    character), or ``None``: checked before the file system sees it."""
    if len(text) > limits.MAX_PATH:
        return f"path of {len(text):,} characters (at most {limits.MAX_PATH:,})"
    if any(len(part) > 255 for part in text.replace("\\", "/").split("/")):
        return "a part of the path is longer than 255 characters"
    if not text.isprintable():
        return "the path holds a control character"
    return None


def is_file(path: Path) -> bool:
    """``path.is_file()``, false where the system refuses to look."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


def resolve(name_or_path: str | Path) -> Path:
    """The file for a bundled scenario name or a path; :class:`ScenarioError` if neither."""
    text = str(name_or_path)
    problem = path_problem(text)
    if problem is not None:
        raise ScenarioError(f"{short(text)}: not a scenario name or path: {problem}")
    candidate = bundled_dir() / f"{text}.yaml"
    if "/" not in text and not text.endswith((".yaml", ".yml")) and is_file(candidate):
        return candidate
    path = Path(text)
    if is_file(path):
        return path
    raise ScenarioError(
        f"{text}: no such scenario file or bundled scenario "
        f"(bundled: {', '.join(bundled_names())})"
    )


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario by bundled name or path."""
    path = resolve(name_or_path)
    data = read_limited(path, ScenarioError)
    return parse_scenario(data, source=str(path), default_name=path.stem)


def parse_scenario(data: bytes | str, source: str = "<memory>",
                   default_name: str = "scenario") -> Scenario:
    """Validate the YAML text of a scenario file; ``source`` names it in error messages."""
    raw = data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data
    text = decode(raw, source, ScenarioError)
    content_hash = hashlib.sha256(raw).hexdigest()
    try:
        doc = parse_yaml(text)
    except Malformed as error:
        raise ScenarioError(f"{source}: not valid YAML{error.at}: {error.problem}") from None
    return _Parser(source).scenario(doc, content_hash, default_name)


class _Parser(FieldReader):
    error = ScenarioError

    def __init__(self, source: str):
        super().__init__(source)
        self.source = source

    def unknown_keys(self, mapping: dict, allowed: set[str], field: str) -> None:
        unknown = sorted(set(map(str, mapping)) - allowed)
        if unknown:
            prefix = f"{field}." if field else ""
            key = unknown[0] if len(unknown[0]) <= 40 and unknown[0].isprintable() else short(unknown[0], 40)
            raise self.fail(
                f"{prefix}{key}",
                f"unknown key (allowed: {', '.join(sorted(allowed))})",
            )

    def at_most(self, value: list, field: str, limit: int, what: str) -> None:
        """Refuse a list longer than ``limit`` before reading its entries."""
        if len(value) > limit:
            raise self.fail(field, f"{len(value):,} {what}, at most {limit:,} (docs/scenarios.md, Limits)")

    def free_cell(self, value: Any, field: str, obstacles: np.ndarray) -> Position:
        x, y = self.cell(value, field)
        height, width = obstacles.shape
        if not (0 <= x < width and 0 <= y < height):
            raise self.fail(
                field, f"cell [{short(x, 35)}, {short(y, 35)}] is off the map "
                       f"(x in 0..{width - 1}, y in 0..{height - 1})"
            )
        if obstacles[y, x]:
            raise self.fail(field, f"cell [{x}, {y}] is a static obstacle")
        return (x, y)

    def direction(self, value: Any, field: str) -> str:
        if not isinstance(value, str) or value not in DELTAS or value == "stop":
            raise self.fail(field, f"expected one of up, left, right, down, got {short(value)}")
        return value

    def obstacles(self, value: Any) -> np.ndarray:
        if value is not None and not isinstance(value, str):
            raise self.fail(
                "map", f"expected a block of text rows ('map: |'), got {type(value).__name__}"
            )
        if not value or not value.strip():
            raise self.fail("map", "empty map: expected rows of '.' (free) and '#' (obstacle)")
        rows = [row.strip() for row in value.strip("\n").splitlines()]
        if len(rows) > limits.MAX_HEIGHT:
            raise self.fail("map", f"{len(rows):,} rows, at most {limits.MAX_HEIGHT} (docs/scenarios.md, Limits)")
        widest = max(len(row) for row in rows)
        if widest > limits.MAX_WIDTH:
            raise self.fail("map", f"a row of {widest:,} cells, at most {limits.MAX_WIDTH} (docs/scenarios.md, Limits)")
        if any(not row for row in rows):
            raise self.fail("map", "empty row in the map")
        widths = {len(row) for row in rows}
        if len(widths) != 1:
            for number, row in enumerate(rows, start=1):
                if len(row) != len(rows[0]):
                    raise self.fail(
                        "map",
                        f"ragged map: row {number} has {len(row)} cells, row 1 has {len(rows[0])}",
                    )
        for number, row in enumerate(rows, start=1):
            bad = row.replace(MAP_FREE, "").replace(MAP_OBSTACLE, "")
            if bad:
                column = next(i for i, char in enumerate(row) if char not in (MAP_FREE, MAP_OBSTACLE))
                raise self.fail(
                    "map",
                    f"row {number}, column {column + 1}: unknown map character {row[column]!r} "
                    f"(use '{MAP_FREE}' free, '{MAP_OBSTACLE}' obstacle)",
                )
        grid = np.array([[char == MAP_OBSTACLE for char in row] for row in rows], dtype=bool)
        return np.ascontiguousarray(grid[::-1])  # top row first in the file, y = 0 at the bottom

    def motion(self, value: Any, field: str) -> ScriptMotion | AheadMotion:
        if not isinstance(value, dict):
            raise self.fail(field, "expected a mapping with a 'type' (script or ahead)")
        kind = value.get("type")
        if kind == "script":
            return self.script(value, field)
        if kind == "ahead":
            self.unknown_keys(value, _AHEAD_KEYS, field)
            if "direction" not in value:
                raise self.fail(f"{field}.direction", "missing (up, left, right or down)")
            return AheadMotion(
                direction=self.direction(value["direction"], f"{field}.direction"),
                period=self.integer(value.get("period", 1), f"{field}.period", minimum=1),
                phase=self.integer(value.get("phase", 0), f"{field}.phase", minimum=0),
                yields=self.boolean(value.get("yields", False), f"{field}.yields"),
                respawn=self.boolean(value.get("respawn", False), f"{field}.respawn"),
            )
        raise self.fail(f"{field}.type", f"expected 'script' or 'ahead', got {short(kind)}")

    def script(self, value: dict, field: str) -> ScriptMotion:
        """``moves`` (at most :data:`~learch.core.limits.MAX_SCRIPT` letters) and ``loop``."""
        self.unknown_keys(value, _SCRIPT_KEYS, field)
        moves = value.get("moves", "")
        if not isinstance(moves, str):
            raise self.fail(f"{field}.moves", f"expected a string of move letters, got {short(moves)}")
        moves = moves.replace(" ", "").upper()
        if len(moves) > limits.MAX_SCRIPT:
            raise self.fail(f"{field}.moves", f"{len(moves):,} move letters, at most "
                                              f"{limits.MAX_SCRIPT:,} (docs/scenarios.md, Limits)")
        for i, letter in enumerate(moves):
            if letter not in LETTERS:
                raise self.fail(
                    f"{field}.moves",
                    f"bad move letter {letter!r} at position {i + 1} (use U, L, S, R, D)",
                )
        loop = self.boolean(value.get("loop", False), f"{field}.loop")
        return ScriptMotion(moves=moves, loop=loop)

    def scenario(self, doc: Any, content_hash: str, default_name: str) -> Scenario:
        """The whole file, checked field by field in a fixed order (the first mistake wins)."""
        self.top_level(doc)
        name, description = self.naming(doc, default_name)
        obstacles = self.obstacles(doc["map"])
        starts = self.starts(doc, obstacles)
        waypoints = self.waypoints(doc["waypoints"], obstacles)
        for i, start in enumerate(starts):
            if start == waypoints[0]:
                field = "robot" if "robot" in doc else f"starts[{i}]"
                raise self.fail(field, f"cell [{start[0]}, {start[1]}] is the first waypoint")
        commands = self.commands(doc.get("commands", list(COMMANDS)))
        open_edges = self.open_edges(doc.get("open_edges", []))
        horizon = self.integer(doc.get("horizon", 200), "horizon", minimum=1,
                               maximum=limits.MAX_HORIZON)
        if "agents" in doc and (doc["agents"] is None or doc["agents"] == []):
            # A file cut right after "agents:" must not load as a world without agents.
            raise self.fail("agents", "empty; remove the key for a world without agents")
        agents = self.agents(doc.get("agents", []), obstacles, starts)
        scenario = Scenario(
            name=name,
            description=description.strip(),
            obstacles=obstacles,
            starts=starts,
            waypoints=waypoints,
            agents=agents,
            commands=commands,
            open_edges=open_edges,
            horizon=horizon,
            source=self.source,
            content_hash=content_hash,
        )
        check_scripts(scenario, self.fail)
        return scenario

    def top_level(self, doc: Any) -> None:
        """A mapping of known keys with a map, waypoints and either ``robot`` or ``starts``."""
        if not isinstance(doc, dict):
            raise ScenarioError(f"{self.source}: expected a YAML mapping at the top level")
        self.unknown_keys(doc, _TOP_KEYS, "")
        for required in ("map", "waypoints"):
            if required not in doc:
                raise self.fail(required, "missing")
        if "robot" in doc and "starts" in doc:
            raise self.fail("starts", "give either 'robot' (one start) or 'starts', not both")
        if "robot" not in doc and "starts" not in doc:
            raise self.fail("robot", "missing (the robot's start cell [x, y])")

    def naming(self, doc: dict, default_name: str) -> tuple[str, str]:
        """``name`` (default: the file's stem) and ``description``."""
        name = self.string(doc.get("name", default_name), "name", max_length=limits.MAX_NAME)
        description = doc.get("description", "")
        if not isinstance(description, str):
            raise self.fail("description", f"expected a string, got {short(description)}")
        return name, description

    def starts(self, doc: dict, obstacles: np.ndarray) -> tuple[Position, ...]:
        """The robot's start cells: ``robot`` (one) or ``starts`` (a list, no repeats)."""
        if "robot" in doc:
            return (self.free_cell(doc["robot"], "robot", obstacles),)
        raw_starts = doc["starts"]
        if not isinstance(raw_starts, list) or not raw_starts:
            raise self.fail("starts", "expected a non-empty list of cells [x, y]")
        self.at_most(raw_starts, "starts", limits.MAX_STARTS, "starts")
        starts = tuple(
            self.free_cell(cell, f"starts[{i}]", obstacles) for i, cell in enumerate(raw_starts)
        )
        if len(set(starts)) != len(starts):
            raise self.fail("starts", "the same cell is listed twice")
        return starts

    def waypoints(self, value: Any, obstacles: np.ndarray) -> tuple[Position, ...]:
        """Free cells, none repeating the one before it."""
        if not isinstance(value, list) or not value:
            raise self.fail("waypoints", "expected a non-empty list of cells [x, y]")
        self.at_most(value, "waypoints", limits.MAX_WAYPOINTS, "waypoints")
        waypoints = tuple(
            self.free_cell(cell, f"waypoints[{i}]", obstacles) for i, cell in enumerate(value)
        )
        for i in range(1, len(waypoints)):
            if waypoints[i] == waypoints[i - 1]:
                raise self.fail(
                    f"waypoints[{i}]",
                    f"cell [{waypoints[i][0]}, {waypoints[i][1]}] repeats the waypoint before it",
                )
        return waypoints

    def commands(self, value: Any) -> tuple[str, ...]:
        """The robot's commands, ``stop`` among them, in :data:`COMMANDS` order."""
        if not isinstance(value, list) or not value:
            raise self.fail("commands", "expected a non-empty list of commands")
        for i, command in enumerate(value):
            if not isinstance(command, str) or command not in COMMANDS:
                raise self.fail(
                    f"commands[{i}]", f"unknown command {short(command)} (use {', '.join(COMMANDS)})"
                )
        if "stop" not in value:
            raise self.fail("commands", "must include 'stop'")
        return tuple(c for c in COMMANDS if c in value)

    def open_edges(self, value: Any) -> frozenset[str]:
        """Map edges seen as clear space (top, bottom, left, right)."""
        if not isinstance(value, list):
            raise self.fail("open_edges", "expected a list of edges (top, bottom, left, right)")
        for i, edge in enumerate(value):
            if not isinstance(edge, str) or edge not in EDGES:
                raise self.fail(
                    f"open_edges[{i}]", f"unknown edge {short(edge)} (use {', '.join(EDGES)})"
                )
        return frozenset(value)

    def agents(self, value: Any, obstacles: np.ndarray,
               starts: tuple[Position, ...]) -> tuple[AgentSpec, ...]:
        """Each agent on its own free cell, not on a robot start."""
        if not isinstance(value, list):
            raise self.fail("agents", "expected a list of agents")
        self.at_most(value, "agents", limits.MAX_AGENTS, "agents")
        agents = []
        taken: dict[Position, str] = {}
        robot_starts = set(starts)
        for i, entry in enumerate(value):
            field = f"agents[{i}]"
            agent_name, start = self.agent_placement(entry, field, f"agent{i + 1}", obstacles)
            if start in taken:
                raise self.fail(
                    f"{field}.start",
                    f"cell [{start[0]}, {start[1]}] already holds agent {short(taken[start])}",
                )
            if start in robot_starts:
                raise self.fail(
                    f"{field}.start", f"cell [{start[0]}, {start[1]}] is a start of the robot"
                )
            taken[start] = agent_name
            motion = self.motion(entry["motion"], f"{field}.motion")
            agents.append(AgentSpec(agent_name, start, motion))
        return tuple(agents)

    def agent_placement(self, entry: Any, field: str, default_name: str,
                        obstacles: np.ndarray) -> tuple[str, Position]:
        """An agent's name and start cell (its motion is read once the start is known good)."""
        if not isinstance(entry, dict):
            raise self.fail(field, "expected a mapping with 'start' and 'motion'")
        self.unknown_keys(entry, _AGENT_KEYS, field)
        agent_name = self.string(entry.get("name", default_name), f"{field}.name",
                                 max_length=limits.MAX_NAME)
        if "start" not in entry:
            raise self.fail(f"{field}.start", "missing")
        if "motion" not in entry:
            raise self.fail(f"{field}.motion", "missing")
        return agent_name, self.free_cell(entry["start"], f"{field}.start", obstacles)
