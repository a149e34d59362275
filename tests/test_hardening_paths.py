"""Bad input to the file loaders, continued (tests/test_hardening.py): type checks that
crashed, an empty agents key, restricted scenario paths, the vectorised script check."""

from __future__ import annotations

import json
import os
import random
import re

import pytest

from hardening_cases import CREATED, SMALL, demo_error, scenario_error, stops
from learch.core.errors import UserError
from learch.core.fields import FieldReader
from learch.core.parsing import parse_yaml
from learch.core.scenario import ScenarioError, bundled_dir, load_scenario, parse_scenario
from learch.core.tracks import check_scripts
from learch.core.world import DELTAS, LETTERS
from learch.demos.files import (
    ANYWHERE,
    REFUSED_PATH,
    Demonstration,
    DemonstrationError,
    dumps,
    load_demonstration,
    load_folder,
    loads,
    save_demonstration,
)


# --------------------------------------------------------------------------------------------
# 5. Type checks that crashed


def test_a_list_as_direction_is_a_one_line_error():
    text = SMALL.replace("{type: script, moves: LR, loop: true}", "{type: ahead, direction: [up]}")
    scenario_error(text, r"agents\[0\]\.motion\.direction: expected one of up, left, right, down, got \['up'\]$")


@pytest.mark.parametrize("path, match", [
    ("/" + "a" * 5000, r"scenario_path: path of 5,001 characters \(at most 1,024\)$"),
    ("/tmp/" + "a" * 300 + "/x.yaml", r"scenario_path: a part of the path is longer than 255 characters$"),
    ("/tmp/x\u0000.yaml", r"scenario_path: the path holds a control character$"),
])
def test_odd_scenario_paths_are_refused_before_the_file_system_sees_them(path, match):
    text = stops("gateway-yield", 3).decode().replace("scenario_path: null", f"scenario_path: {json.dumps(path)}")
    text = text.replace('scenario: "gateway-yield"', 'scenario: "mine"')
    demo_error(text, match)


def test_odd_scenario_names_on_the_command_line():
    for name in ("x" * 5000, "bad\u0000name", "a/" + "b" * 300):
        with pytest.raises(ScenarioError) as info:
            load_scenario(name)
        assert "\n" not in str(info.value) and len(str(info.value)) < 200


def test_a_time_beyond_year_9999_in_utc_is_refused():
    text = stops("gateway-yield", 3).decode().replace(CREATED, "9999-12-31T23:59:59-14:00")
    demo_error(text, r"created: not an ISO 8601 time: '9999-12-31T23:59:59-14:00'$")


# --------------------------------------------------------------------------------------------
# 6. An empty agents key


@pytest.mark.parametrize("value", ["", " ~", " []"])
def test_an_empty_agents_key_is_refused(value):
    text = SMALL.split("agents:")[0] + f"agents:{value}\n"
    scenario_error(text, r"^bad\.yaml: agents: empty; remove the key for a world without agents$")
    assert not parse_scenario(SMALL.split("agents:")[0], source="ok.yaml").agents


def test_no_bundled_scenario_has_an_empty_agents_key():
    for path in bundled_dir().glob("*.yaml"):
        doc = parse_yaml(path.read_text())
        assert "agents" not in doc or doc["agents"], path.name


# --------------------------------------------------------------------------------------------
# 7. Restricted scenario paths for uploads


@pytest.fixture
def own(tmp_path):
    """A scenario file outside the bundle and a demonstration file that records its path."""
    folder = tmp_path / "data"
    folder.mkdir()
    path = folder / "own.yaml"
    path.write_text(SMALL)
    demo = Demonstration(scenario=load_scenario(path), start=(0, 0), commands=("up", "right"),
                         source="human", created=CREATED)
    return folder, path, dumps(demo).decode()


def test_a_path_inside_the_allowed_folders_loads(own):
    folder, path, text = own
    assert loads(text, name="d.yaml", scenario_folders=[folder]).scenario.source == str(path)
    assert loads(text, name="d.yaml", scenario_folders=ANYWHERE).commands == ("up", "right")
    with pytest.raises(DemonstrationError, match=re.escape(f"scenario_path: {REFUSED_PATH}")):
        loads(text, name="d.yaml")  # the default: no recorded path outside the bundled worlds


@pytest.mark.parametrize("target", ["/etc/passwd", "/nowhere/x.yaml", "/etc", "/dev/zero",
                                    "OWN", "OWN/../own.yaml", "LINK"])
def test_a_path_outside_gives_one_neutral_error(own, tmp_path, target):
    folder, path, text = own
    link = folder / "link.yaml"
    outside = tmp_path / "outside.yaml"
    outside.write_text(SMALL)
    os.symlink(outside, link)
    target = {"OWN": str(path), "OWN/../own.yaml": f"{folder}/../data/own.yaml", "LINK": str(link)}.get(target, target)
    text = text.replace(json.dumps(str(path.resolve())), json.dumps(target))
    allowed = [] if target == str(path) else [folder]
    message = demo_error(text, r"^d\.yaml: scenario_path: not a scenario this loader may read",
                         scenario_folders=allowed)
    assert message == f"d.yaml: scenario_path: {REFUSED_PATH}"


def test_a_refused_path_falls_back_to_a_bundled_name(tmp_path):
    text = stops("gateway-yield", 3).decode().replace("scenario_path: null", 'scenario_path: "/etc/passwd"')
    assert loads(text, name="d.yaml", scenario_folders=()).scenario.name == "gateway-yield"


def test_load_folder_passes_the_restriction_on(own, tmp_path):
    folder, path, text = own
    demos = tmp_path / "demos"
    demos.mkdir()
    (demos / "a.yaml").write_text(text)
    assert len(load_folder(demos, scenario_folders=ANYWHERE)[0]) == 1
    assert len(load_folder(demos, scenario_folders=[folder])[0]) == 1
    loaded, warnings = load_folder(demos, scenario_folders=[tmp_path / "elsewhere"])
    assert loaded == [] and warnings == [f"skipped {demos / 'a.yaml'}: scenario_path: {REFUSED_PATH}"]


# --------------------------------------------------------------------------------------------
# The vectorised script check agrees with the tick-by-tick reading it replaced


def reference_check(scenario, fail):
    """The loader's former check of scripted agents, tick by tick."""
    tracks = {}
    for i, spec in enumerate(scenario.agents):
        if spec.motion.kind != "script":
            continue
        tracks[i] = track = [spec.start]
        x, y = spec.start
        moves = spec.motion.moves
        for tick in range(scenario.horizon):
            if not moves or (tick >= len(moves) and not spec.motion.loop):
                break
            letter = moves[tick % len(moves)]
            dx, dy = DELTAS[LETTERS[letter]]
            x, y = x + dx, y + dy
            if not scenario.in_bounds((x, y)):
                raise fail(f"agents[{i}].motion.moves", f"move {letter!r} at tick {tick} takes agent {spec.name!r} off the map to [{x}, {y}]")
            if scenario.obstacles[y, x]:
                raise fail(f"agents[{i}].motion.moves", f"move {letter!r} at tick {tick} takes agent {spec.name!r} into the obstacle at [{x}, {y}]")
            track.append((x, y))
    indices = sorted(tracks)

    def at(i, tick):
        return tracks[i][min(tick, len(tracks[i]) - 1)]

    for tick in range(scenario.horizon + 1):
        for a, i in enumerate(indices):
            for j in indices[a + 1:]:
                pi, pj = at(i, tick), at(j, tick)
                names = f"agents {scenario.agents[i].name!r} and {scenario.agents[j].name!r}"
                if pi == pj:
                    raise fail(f"agents[{j}].motion.moves", f"{names} both stand on [{pi[0]}, {pi[1]}] at tick {tick}")
                if tick > 0 and pi == at(j, tick - 1) and pj == at(i, tick - 1):
                    raise fail(f"agents[{j}].motion.moves", f"{names} swap cells [{pj[0]}, {pj[1]}] and [{pi[0]}, {pi[1]}] during tick {tick - 1}")


def random_world(rng: random.Random) -> str:
    width, height = rng.randint(2, 6), rng.randint(1, 5)
    rows = ["".join("#" if rng.random() < 0.15 else "." for _ in range(width)) for _ in range(height)]
    rows[-1] = "." + rows[-1][1:]
    rows[0] = rows[0][:-1] + "."
    cells = [(x, y) for x in range(width) for y in range(height) if rows[height - 1 - y][x] == "."]
    rng.shuffle(cells)
    cells = [c for c in cells if c not in ((0, 0), (width - 1, height - 1))]
    agents = "".join(
        f"  - {{start: [{x}, {y}], motion: {{type: script, moves: "
        f"'{''.join(rng.choice('UDLRS') for _ in range(rng.randint(0, 5)))}', loop: {rng.random() < 0.5}}}}}\n"
        for x, y in cells[: rng.randint(1, 4)])
    return (f"map: |\n" + "".join(f"  {row}\n" for row in rows) + "robot: [0, 0]\n"
            f"waypoints: [[{width - 1}, {height - 1}]]\nhorizon: {rng.randint(1, 12)}\n"
            f"agents:\n{agents}")


def outcome(check, scenario) -> str | None:
    try:
        check(scenario, FieldReader("r.yaml").fail)
    except UserError as error:
        return str(error)
    return None


def test_vectorised_script_check_matches_the_reference(monkeypatch):
    monkeypatch.setattr("learch.core.scenario.check_scripts", lambda scenario, fail: None)
    rng = random.Random(7)
    seen = {"passed": 0, "refused": 0}
    for _ in range(600):
        try:
            unchecked = parse_scenario(random_world(rng), source="r.yaml")
        except ScenarioError:
            continue  # a mistake elsewhere in the random world
        expected = outcome(reference_check, unchecked)
        assert outcome(check_scripts, unchecked) == expected
        seen["passed" if expected is None else "refused"] += 1
    assert seen["passed"] > 50 and seen["refused"] > 50


def test_save_still_works_for_times_near_the_edge(tmp_path):
    demo = Demonstration(scenario=load_scenario("gateway-yield"), start=(0, 0), commands=("stop",),
                         source="human", created="9999-12-31T23:59:59+00:00")
    path = save_demonstration(demo, tmp_path)
    assert "99991231T235959Z" in path.name and load_demonstration(path) == demo

