"""``learch-nav demo``: scripted demonstrations to files; user mistakes exit 2 with one line."""

from __future__ import annotations

import re

import pytest

from learch.cli import main
from learch.core.scenario import load_scenario
from learch.demos.files import load_demonstration, load_folder
from learch.expert.demonstrator import Demonstrator


def run(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse usage errors
        code = exit_.code
    out, err = capsys.readouterr()
    return code, out, err


def test_writes_count_files_that_load_back(tmp_path, capsys):
    out_dir = tmp_path / "demos"
    code, out, err = run(["demo", "--scenario", "complex", "--expert", "--count", "3",
                          "--seed", "1", "--out", str(out_dir)], capsys)
    assert code == 0, err
    files = sorted(out_dir.glob("*.yaml"))
    assert len(files) == 3
    lines = out.strip().splitlines()
    assert len(lines) == 3
    for file in files:
        assert sum(str(file) in line for line in lines) == 1  # each file printed once
    demos = [load_demonstration(f) for f in files]
    assert sorted(d.seed for d in demos) == [1, 2, 3]
    assert all(d.source == "expert:smooth" and d.worlds()[-1].done for d in demos)
    loaded, warnings = load_folder(out_dir)
    assert len(loaded) == 3 and warnings == []


def test_style_and_noise_are_recorded(tmp_path, capsys):
    code, _, err = run(["demo", "--scenario", "smooth-turn", "--expert", "--style", "lining",
                        "--noise", "0.3", "--out", str(tmp_path)], capsys)
    assert code == 0, err
    (file,) = tmp_path.glob("*.yaml")
    demo = load_demonstration(file)
    assert demo.source == "expert:lining" and demo.seed == 0
    # Style and noise reach the demonstrator: the file holds exactly its demonstration.
    expected = Demonstrator("lining", noise=0.3).demonstrate(
        load_scenario("smooth-turn"), seed=0, created=demo.created)
    assert demo == expected


@pytest.mark.parametrize("extra, match", [
    ([], "--expert: required; human demonstrations are made in the app"),
    (["--expert", "--style", "wobbly"], "--style: invalid choice"),
    (["--expert", "--count", "0"], "--count: must be at least 1"),
    (["--expert", "--noise", "1.5"], r"--noise: must be in \[0, 1\]"),
    (["--expert", "--noise", "-0.5"], r"--noise: must be in \[0, 1\]"),
    (["--expert", "--count", "two"], "--count: invalid int value"),
])
def test_bad_arguments_exit_2_with_one_line(tmp_path, capsys, extra, match):
    code, out, err = run(["demo", "--scenario", "simple-dynamic", "--out", str(tmp_path / "d"),
                          *extra], capsys)
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert err.startswith("learch-nav: error:")
    assert re.search(match, err)
    assert not (tmp_path / "d").exists()


def test_bad_scenario_exits_2(tmp_path, capsys):
    code, _, err = run(["demo", "--scenario", "no-such-world", "--expert", "--out",
                        str(tmp_path)], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "no-such-world" in err


def test_out_is_a_file_exits_2(tmp_path, capsys):
    target = tmp_path / "a-file"
    target.write_text("x")
    code, _, err = run(["demo", "--scenario", "simple-dynamic", "--expert", "--out",
                        str(target)], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "--out:" in err and "is a file" in err


def test_unsolvable_scenario_exits_2(tmp_path, capsys):
    scenario = tmp_path / "far.yaml"
    scenario.write_text("name: far\nmap: |\n  ........\nrobot: [0, 0]\nwaypoints: [[7, 0]]\n"
                        "horizon: 3\n")
    code, _, err = run(["demo", "--scenario", str(scenario), "--expert", "--out",
                        str(tmp_path / "d")], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "no plan" in err and "far.yaml" in err
