"""``learch-nav scenarios`` and ``learch-nav show``; user mistakes give status 2 and one line."""

from __future__ import annotations

import subprocess
import sys

import pytest

from learch.cli import main
from learch.render.ascii import AGENT_GLYPHS, world_to_ascii
from learch.core.scenario import bundled_names, load_scenario
from learch.core.world import initial_world, rollout

BAD_FILES = {
    "unknown key": "map: |\n  ..\nrobot: [0, 0]\nwaypoints: [[1, 0]]\nspeed: 3\n",
    "robot on an obstacle": "map: |\n  .#\nrobot: [1, 0]\nwaypoints: [[0, 0]]\n",
    "agent off the map": (
        "map: |\n  ..\nrobot: [0, 0]\nwaypoints: [[1, 0]]\n"
        "agents: [{start: [5, 5], motion: {type: script, moves: S}}]\n"),
    "waypoint on an obstacle": "map: |\n  .#\nrobot: [0, 0]\nwaypoints: [[1, 0]]\n",
    "two agents on one cell": (
        "map: |\n  ...\nrobot: [0, 0]\nwaypoints: [[1, 0]]\n"
        "agents: [{start: [2, 0], motion: {type: script, moves: S}},"
        " {start: [2, 0], motion: {type: script, moves: S}}]\n"),
    "bad move letter": (
        "map: |\n  ...\nrobot: [0, 0]\nwaypoints: [[1, 0]]\n"
        "agents: [{start: [2, 0], motion: {type: script, moves: SQ}}]\n"),
    "empty map": "map: ''\nrobot: [0, 0]\nwaypoints: [[1, 0]]\n",
    "ragged map": "map: |\n  ...\n  ..\nrobot: [0, 0]\nwaypoints: [[1, 0]]\n",
    "not YAML": "map: [unclosed\n  robot: {\n",
}


def run_cli(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_scenarios_lists_every_bundled_one_with_its_description(capsys):
    code, out, err = run_cli(["scenarios"], capsys)
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert [line.split()[0] for line in lines] == bundled_names()
    for line in lines:
        name = line.split()[0]
        assert line[len(name):].strip() == load_scenario(name).description


def test_show_draws_the_start_world(capsys):
    code, out, err = run_cli(["show", "--scenario", "simple-dynamic"], capsys)
    assert code == 0 and err == ""
    scenario = load_scenario("simple-dynamic")
    lines = out.splitlines()
    header, rows = lines[0], lines[1:1 + scenario.height]
    for part in ("simple-dynamic", "3x8", "tick 0/30", "waypoint 1/1 at (1, 7)"):
        assert part in header
    assert rows[0][1] == "1"  # the goal, top middle
    x, y = scenario.starts[0]
    assert rows[scenario.height - 1 - y][x] == "R"
    for spec in scenario.agents:
        x, y = spec.start
        assert rows[scenario.height - 1 - y][x] in "^o"
    assert lines[-1].startswith("legend:")


def test_show_start_and_tick(capsys):
    code, out, _ = run_cli(["show", "--scenario", "trap", "--start", "0", "8", "--tick", "3"], capsys)
    assert code == 0
    scenario = load_scenario("trap")
    world = rollout(initial_world(scenario, (0, 8)), ["stop"] * 3)[-1]
    assert out.startswith(world_to_ascii(world) + "\n")
    assert "tick 3/40" in out.splitlines()[0] and out.splitlines()[1][0] == "R"


def test_show_accepts_a_path(tmp_path, capsys):
    path = tmp_path / "tiny.yaml"
    path.write_text("map: |\n  .#.\n  ...\nrobot: [0, 0]\nwaypoints: [[2, 1], [2, 0]]\n")
    code, out, _ = run_cli(["show", "--scenario", str(path)], capsys)
    assert code == 0
    assert out.splitlines()[1:3] == [".#1", "R.2"]


def test_world_to_ascii_glyphs(scenario_from):
    s = scenario_from(
        """
        map: |
          .....
          ##...
        robot: [2, 0]
        waypoints: [[4, 1], [0, 1]]
        agents:
          - {start: [3, 1], motion: {type: script, moves: L}}
          - {start: [4, 0], motion: {type: ahead, direction: up, period: 2, phase: 1}}
          - {start: [3, 0], motion: {type: script, moves: ""}}
        """
    )
    world = initial_world(s)
    assert world_to_ascii(world, with_header=False) == "2..<1\n##Roo"
    world = rollout(world, ["right"])[-1]  # the robot steps onto the standing agent
    assert world_to_ascii(world, with_header=False).splitlines()[1] == "##.X^"
    assert "collisions 1" in world_to_ascii(world).splitlines()[0]
    assert set(AGENT_GLYPHS) == {"up", "left", "stop", "right", "down"}


def test_world_to_ascii_after_the_last_waypoint(open_room):
    world = rollout(initial_world(open_room), ["right"] * 4 + ["up"] * 4)[-1]
    text = world_to_ascii(world)
    assert "all 1 waypoints reached" in text.splitlines()[0]
    assert "1" not in "".join(text.splitlines()[1:])


@pytest.mark.parametrize("kind", sorted(BAD_FILES))
def test_show_bad_file_is_status_2_and_one_line(kind, tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(BAD_FILES[kind])
    code, out, err = run_cli(["show", "--scenario", str(path)], capsys)
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1
    assert err.startswith(f"learch-nav: error: {path}: ")


@pytest.mark.parametrize(
    "argv, message",
    [(["show", "--scenario", "no-such-world"], "no such scenario file or bundled scenario"),
     (["show", "--scenario", "trap", "--start", "1", "5"], "is a static obstacle"),
     (["show", "--scenario", "trap", "--start", "3", "4"], "holds agent 'blocker'"),
     (["show", "--scenario", "trap", "--start", "9", "9"], "is off the map"),
     (["show", "--scenario", "trap", "--tick", "-1"], "--tick: expected 0..40"),
     (["show", "--scenario", "trap", "--tick", "41"], "--tick: expected 0..40")],
)
def test_show_bad_arguments_are_status_2_and_one_line(argv, message, capsys):
    code, out, err = run_cli(argv, capsys)
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1 and message in err


def test_through_a_real_process_bad_file_and_missing_argument(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(BAD_FILES["ragged map"])
    for argv, message in (
        (["show", "--scenario", str(path)], "ragged map"),
        (["show"], "--scenario"),
    ):
        result = subprocess.run(
            [sys.executable, "-m", "learch", *argv], capture_output=True, text=True, timeout=60
        )
        assert result.returncode == 2 and result.stdout == ""
        assert len(result.stderr.splitlines()) == 1, result.stderr
        assert message in result.stderr and "Traceback" not in result.stderr


def test_through_a_real_process_scenarios():
    result = subprocess.run(
        [sys.executable, "-m", "learch", "scenarios"], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 0 and result.stderr == ""
    assert len(result.stdout.splitlines()) == len(bundled_names())


def test_every_subcommand_module_is_registered():
    from learch.cli import build_parser
    from learch.commands import MODULES

    parser = build_parser()
    (subparsers,) = [a for a in parser._actions if a.dest == "command"]
    assert list(subparsers.choices) == list(MODULES)


def test_a_subcommand_module_that_cannot_be_imported_is_an_error(monkeypatch):
    import learch.cli

    monkeypatch.setattr(learch.cli, "MODULES", ("scenarios", "no_such_subcommand"))
    with pytest.raises(ModuleNotFoundError, match="learch.commands.no_such_subcommand"):
        learch.cli.build_parser()
