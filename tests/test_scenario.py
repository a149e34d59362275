"""Scenario files: the loader's conventions and one test per kind of mistake."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from learch.core.errors import UserError
from learch.core.scenario import (
    ScenarioError,
    bundled_dir,
    bundled_names,
    load_scenario,
    parse_scenario,
)
from learch.core.world import initial_world

GOOD = """\
name: good
description: "A small good world."
map: |
  ....
  .#..
  ....
robot: [0, 0]
waypoints: [[3, 2], [0, 2]]
agents:
  - name: walker
    start: [3, 0]
    motion: {type: script, moves: UUDD, loop: true}
  - name: runner
    start: [2, 1]
    motion: {type: ahead, direction: left, period: 2, phase: 1, yields: true, respawn: true}
"""


def parse(text: str):
    return parse_scenario(textwrap.dedent(text), source="bad.yaml")


def test_good_file_and_its_defaults():
    s = parse(GOOD)
    assert (s.name, s.description, s.width, s.height) == ("good", "A small good world.", 4, 3)
    assert s.starts == ((0, 0),) and s.waypoints == ((3, 2), (0, 2))
    assert s.commands == ("up", "left", "stop", "right", "down")  # default: all five
    assert s.open_edges == frozenset() and s.horizon == 200
    walker, runner = s.agents
    assert (walker.motion.kind, walker.motion.moves, walker.motion.loop) == ("script", "UUDD", True)
    assert (runner.motion.direction, runner.motion.period, runner.motion.phase) == ("left", 2, 1)
    assert runner.motion.yields and runner.motion.respawn
    assert s.source == "bad.yaml" and len(s.content_hash) == 64


def test_map_is_written_top_row_first_and_indexed_y_from_the_bottom():
    s = parse(GOOD)
    # the obstacle is in the middle row of the file, second column: x = 1, y = 1
    assert np.argwhere(s.obstacles).tolist() == [[1, 1]]
    assert s.obstacles[1, 1] and not s.is_free((1, 1))
    assert s.ascii_rows() == ["....", ".#..", "...."]
    s2 = parse(GOOD.replace("  ....\n  .#..\n  ....\n", "  #...\n  ....\n  ....\n").replace(
        "[[3, 2], [0, 2]]", "[[3, 2]]"))
    assert s2.obstacles[2, 0] and not s2.obstacles[0, 0]  # top-left of the file is (0, 2)


def test_commands_are_kept_in_the_fixed_order_and_defaults_apply():
    s = parse(GOOD.replace("robot: [0, 0]", "robot: [0, 0]\ncommands: [right, stop, up]"))
    assert s.commands == ("up", "stop", "right")
    s = parse(GOOD.replace("name: good\n", "").replace("description: \"A small good world.\"\n", ""))
    assert s.name == "scenario" and s.description == ""


def test_starts_list():
    s = parse(GOOD.replace("robot: [0, 0]", "starts: [[0, 0], [1, 0]]"))
    assert s.starts == ((0, 0), (1, 0))
    assert initial_world(s).robot == (0, 0)


def test_content_hash_changes_with_the_file():
    assert parse(GOOD).content_hash != parse(GOOD.replace("horizon", "x") + "horizon: 9\n").content_hash
    assert parse(GOOD).content_hash == parse(GOOD).content_hash


def test_bundled_names_and_loading_by_name_or_path(tmp_path):
    names = bundled_names()
    assert "simple-dynamic" in names and "complex" in names
    by_name = load_scenario("simple-dynamic")
    by_path = load_scenario(bundled_dir() / "simple-dynamic.yaml")
    assert by_name.content_hash == by_path.content_hash
    path = tmp_path / "mine.yaml"
    path.write_text(GOOD.replace("name: good\n", ""))
    assert load_scenario(path).name == "mine"  # the name defaults to the file's stem
    assert load_scenario(str(path)).source == str(path)


# --------------------------------------------------------------------------------------------
# One test per kind of mistake: the message is one line naming the file and the field.

MAP_LINES = "  ....\n  .#..\n  ....\n"

MISTAKES = {
    "unknown top-level key": (
        GOOD + "speed: 3\n", r"^bad\.yaml: speed: unknown key \(allowed: "),
    "unknown agent key": (
        GOOD.replace("  - name: walker\n", "  - name: walker\n    colour: red\n"),
        r"^bad\.yaml: agents\[0\]\.colour: unknown key"),
    "unknown motion key": (
        GOOD.replace("moves: UUDD,", "moves: UUDD, speed: 2,"),
        r"^bad\.yaml: agents\[0\]\.motion\.speed: unknown key"),
    "robot on an obstacle": (
        GOOD.replace("robot: [0, 0]", "robot: [1, 1]"),
        r"^bad\.yaml: robot: cell \[1, 1\] is a static obstacle$"),
    "robot off the map": (
        GOOD.replace("robot: [0, 0]", "robot: [4, 0]"),
        r"^bad\.yaml: robot: cell \[4, 0\] is off the map \(x in 0\.\.3, y in 0\.\.2\)$"),
    "start off the map": (
        GOOD.replace("robot: [0, 0]", "starts: [[0, 0], [0, -1]]"),
        r"^bad\.yaml: starts\[1\]: cell \[0, -1\] is off the map"),
    "agent on an obstacle": (
        GOOD.replace("start: [3, 0]", "start: [1, 1]"),
        r"^bad\.yaml: agents\[0\]\.start: cell \[1, 1\] is a static obstacle$"),
    "agent off the map": (
        GOOD.replace("start: [3, 0]", "start: [3, 3]"),
        r"^bad\.yaml: agents\[0\]\.start: cell \[3, 3\] is off the map"),
    "waypoint on an obstacle": (
        GOOD.replace("waypoints: [[3, 2], [0, 2]]", "waypoints: [[3, 2], [1, 1]]"),
        r"^bad\.yaml: waypoints\[1\]: cell \[1, 1\] is a static obstacle$"),
    "waypoint off the map": (
        GOOD.replace("waypoints: [[3, 2], [0, 2]]", "waypoints: [[9, 2]]"),
        r"^bad\.yaml: waypoints\[0\]: cell \[9, 2\] is off the map"),
    "two agents on one cell": (
        GOOD.replace("start: [2, 1]", "start: [3, 0]"),
        r"^bad\.yaml: agents\[1\]\.start: cell \[3, 0\] already holds agent 'walker'$"),
    "agent on a robot start": (
        GOOD.replace("robot: [0, 0]", "starts: [[0, 0], [2, 1]]"),
        r"^bad\.yaml: agents\[1\]\.start: cell \[2, 1\] is a start of the robot$"),
    "bad move letter": (
        GOOD.replace("moves: UUDD", "moves: UUXD"),
        r"^bad\.yaml: agents\[0\]\.motion\.moves: bad move letter 'X' at position 3 \(use U, L, S, R, D\)$"),
    "script into an obstacle": (
        GOOD.replace("start: [3, 0]", "start: [0, 1]").replace("moves: UUDD", "moves: SR"),
        r"^bad\.yaml: agents\[0\]\.motion\.moves: move 'R' at tick 1 takes agent 'walker' into the obstacle at \[1, 1\]$"),
    "looping script off the map": (
        GOOD.replace("moves: UUDD", "moves: U"),
        r"^bad\.yaml: agents\[0\]\.motion\.moves: move 'U' at tick 2 takes agent 'walker' off the map to \[3, 3\]$"),
    "scripted agents meet": (
        GOOD.replace("type: ahead, direction: left, period: 2, phase: 1, yields: true, respawn: true",
                     "type: script, moves: SR"),
        r"^bad\.yaml: agents\[1\]\.motion\.moves: agents 'walker' and 'runner' both stand on \[3, 1\] at tick 3$"),
    "scripted agents swap": (
        GOOD.replace("moves: UUDD, loop: true", "moves: L").replace(
            "type: ahead, direction: left, period: 2, phase: 1, yields: true, respawn: true",
            "type: script, moves: R").replace("start: [2, 1]", "start: [2, 0]"),
        r"^bad\.yaml: agents\[1\]\.motion\.moves: agents 'walker' and 'runner' swap cells "
        r"\[3, 0\] and \[2, 0\] during tick 0$"),
    "bad motion type": (
        GOOD.replace("type: script", "type: teleport"),
        r"^bad\.yaml: agents\[0\]\.motion\.type: expected 'script' or 'ahead', got 'teleport'$"),
    "bad direction": (
        GOOD.replace("direction: left", "direction: stop"),
        r"^bad\.yaml: agents\[1\]\.motion\.direction: expected one of up, left, right, down"),
    "period zero": (
        GOOD.replace("period: 2", "period: 0"),
        r"^bad\.yaml: agents\[1\]\.motion\.period: must be at least 1, got 0$"),
    "yields not a boolean": (
        GOOD.replace("yields: true", "yields: sometimes"),
        r"^bad\.yaml: agents\[1\]\.motion\.yields: expected true or false, got 'sometimes'$"),
    "empty map": (
        GOOD.replace("map: |\n" + MAP_LINES, "map: ''\n"),
        r"^bad\.yaml: map: empty map"),
    "map not text": (
        GOOD.replace("map: |\n" + MAP_LINES, "map: [1, 2]\n"),
        r"^bad\.yaml: map: expected a block of text rows"),
    "ragged map": (
        GOOD.replace(MAP_LINES, "  ....\n  .#.\n  ....\n"),
        r"^bad\.yaml: map: ragged map: row 2 has 3 cells, row 1 has 4$"),
    "unknown map character": (
        GOOD.replace(MAP_LINES, "  ....\n  .#x.\n  ....\n"),
        r"^bad\.yaml: map: row 2, column 3: unknown map character 'x'"),
    "not YAML": (
        "map: [unclosed\nrobot: {\n", r"^bad\.yaml: not valid YAML"),
    "not a mapping": (
        "- just\n- a list\n", r"^bad\.yaml: expected a YAML mapping at the top level$"),
    "empty file": (
        "", r"^bad\.yaml: expected a YAML mapping at the top level$"),
    "missing waypoints": (
        GOOD.replace("waypoints: [[3, 2], [0, 2]]\n", ""), r"^bad\.yaml: waypoints: missing$"),
    "missing robot": (
        GOOD.replace("robot: [0, 0]\n", ""), r"^bad\.yaml: robot: missing"),
    "robot and starts": (
        GOOD.replace("robot: [0, 0]", "robot: [0, 0]\nstarts: [[0, 0]]"),
        r"^bad\.yaml: starts: give either 'robot' \(one start\) or 'starts', not both$"),
    "repeated start": (
        GOOD.replace("robot: [0, 0]", "starts: [[0, 0], [0, 0]]"),
        r"^bad\.yaml: starts: the same cell is listed twice$"),
    "start on the first waypoint": (
        GOOD.replace("robot: [0, 0]", "robot: [3, 2]"),
        r"^bad\.yaml: robot: cell \[3, 2\] is the first waypoint$"),
    "repeated waypoint": (
        GOOD.replace("[[3, 2], [0, 2]]", "[[3, 2], [3, 2]]"),
        r"^bad\.yaml: waypoints\[1\]: cell \[3, 2\] repeats the waypoint before it$"),
    "cell not a pair": (
        GOOD.replace("robot: [0, 0]", "robot: [0, 0, 1]"),
        r"^bad\.yaml: robot: expected a cell \[x, y\] of two integers, got \[0, 0, 1\]$"),
    "unknown command": (
        GOOD + "commands: [up, jump, stop]\n",
        r"^bad\.yaml: commands\[1\]: unknown command 'jump'"),
    "commands without stop": (
        GOOD + "commands: [up, down]\n", r"^bad\.yaml: commands: must include 'stop'$"),
    "unknown edge": (
        GOOD + "open_edges: [top, sideways]\n",
        r"^bad\.yaml: open_edges\[1\]: unknown edge 'sideways'"),
    "horizon zero": (
        GOOD + "horizon: 0\n", r"^bad\.yaml: horizon: must be at least 1, got 0$"),
    "horizon not an integer": (
        GOOD + "horizon: long\n", r"^bad\.yaml: horizon: expected an integer, got 'long'$"),
}


@pytest.mark.parametrize("kind", sorted(MISTAKES))
def test_each_mistake_is_one_line_naming_file_and_field(kind):
    text, match = MISTAKES[kind]
    with pytest.raises(ScenarioError, match=match) as info:
        parse_scenario(text, source="bad.yaml")
    assert isinstance(info.value, UserError)
    assert "\n" not in str(info.value)


def test_not_utf8():
    with pytest.raises(ScenarioError, match=r"^bad\.yaml: not a UTF-8 text file$"):
        parse_scenario(b"\xff\xfe\x00map", source="bad.yaml")


def test_unknown_scenario_name_lists_the_bundled_ones():
    with pytest.raises(ScenarioError, match=r"^no-such-world: no such scenario file or bundled scenario \(bundled: .*complex"):
        load_scenario("no-such-world")


def test_load_names_the_path_in_errors(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text(GOOD + "speed: 3\n")
    with pytest.raises(ScenarioError, match=f"^{path}: speed: unknown key"):
        load_scenario(path)
