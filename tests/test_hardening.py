"""Bad input to the file loaders: one-line errors naming file and field, limits checked before
the work that grows with them, one safe parser for YAML and JSON, restricted scenario paths."""

from __future__ import annotations

import json
import os
import random
import re
import tracemalloc

import pytest

import fuzzing
from learch.core import limits, parsing
from learch.core.errors import SHORT, UserError, short
from learch.core.fields import FieldReader
from learch.core.parsing import Malformed, load_json, load_yaml, parse_json, parse_yaml
from learch.core.scenario import ScenarioError, bundled_dir, load_scenario, parse_scenario
from learch.core.tracks import check_scripts
from learch.core.world import DELTAS, LETTERS
from learch.demos import checks as demo_checks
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

CREATED = "2024-05-06T07:08:09+00:00"

SMALL = """\
name: small
map: |
  ......
  ......
  ......
robot: [0, 0]
waypoints: [[5, 2]]
horizon: 20
agents:
  - name: walker
    start: [3, 1]
    motion: {type: script, moves: LR, loop: true}
"""


def scenario_error(text: str | bytes, match: str) -> str:
    with pytest.raises(ScenarioError, match=match) as info:
        parse_scenario(text, source="bad.yaml")
    message = str(info.value)
    assert message.startswith("bad.yaml: ") and "\n" not in message and len(message) < 300
    return message


def demo_error(data: str | bytes, match: str, **kwargs) -> str:
    with pytest.raises(DemonstrationError, match=match) as info:
        loads(data, name="d.yaml", **kwargs)
    message = str(info.value)
    assert message.startswith("d.yaml: ") and "\n" not in message and len(message) < 300
    return message


def stops(scenario_name: str, count: int) -> bytes:
    """A demonstration file of ``count`` stop commands (its replay checks filled in)."""
    demo = Demonstration(scenario=load_scenario(scenario_name), start=(0, 0),
                         commands=("stop",) * min(count, 1), source="human", created=CREATED)
    text = dumps(demo).decode()
    text = re.sub(r'^commands: .*$', f'commands: "{"S" * count}"', text, flags=re.M)
    text = re.sub(r"^teacher_ticks: .*$", f"teacher_ticks: {count}", text, flags=re.M)
    outcome = "failure" if count >= demo.scenario.horizon else "unfinished"
    text = re.sub(r"^outcome: .*$", f'outcome: "{outcome}"', text, flags=re.M)
    return re.sub(r"^ticks: .*$", f"ticks: {count}", text, flags=re.M).encode()


@pytest.fixture
def count_steps(monkeypatch):
    """The number of ticks replayed by the demonstration loader."""
    calls = []
    real = demo_checks.step
    monkeypatch.setattr(demo_checks, "step", lambda world, command: calls.append(1) or real(world, command))
    return calls


# --------------------------------------------------------------------------------------------
# 1. A demonstration's commands are bounded by its scenario's horizon


def test_more_commands_than_any_horizon_are_refused_before_replay(count_steps):
    demo_error(stops("gateway-yield", 20_000),
               r"^d\.yaml: commands: 20,000 commands, more than any scenario's horizon allows "
               r"\(at most 1,000\)$")
    assert count_steps == []


def test_more_commands_than_the_scenario_horizon_are_refused_before_replay(count_steps):
    horizon = load_scenario("gateway-yield").horizon
    demo_error(stops("gateway-yield", horizon + 1),
               rf"^d\.yaml: commands: {horizon + 1} commands, more than the horizon of scenario "
               rf"'gateway-yield' \({horizon} ticks\)$")
    assert count_steps == []


def test_an_episode_that_ends_at_the_horizon_loads(count_steps):
    horizon = load_scenario("gateway-yield").horizon
    demo = loads(stops("gateway-yield", horizon), name="d.yaml")
    assert len(demo.commands) == horizon and demo.worlds()[-1].timed_out
    assert len(count_steps) == horizon


# --------------------------------------------------------------------------------------------
# 2. Values in messages are short; aliases are refused


def test_short_cuts_values_and_never_raises():
    assert "..." in short("x" * 10_000) and len(short("x" * 10_000)) == SHORT
    assert short(10 ** 5000) == "<an integer of about 5001 digits>"  # repr itself would raise
    assert short([10 ** 5000]) == "[<an integer of about 5001 digits>]"
    assert short("a\nb") == "'a\\nb'" and short(3) == "3" and short(None) == "None"
    nested: list = []
    for _ in range(10_000):
        nested = [nested]
    assert len(short(nested)) <= SHORT

    class Broken:
        def __repr__(self):
            raise RuntimeError("no")

    assert "Broken" in short(Broken())


@pytest.mark.parametrize("value", [10 ** 5000, "x" * 100_000, list(range(100_000)), {"k" * 9000: 1}],
                         ids=["huge int", "long string", "long list", "long key"])
def test_field_reader_messages_are_short(value):
    reader = FieldReader("f.yaml")
    checks = (lambda v, f: reader.integer(v, f, maximum=10), reader.number, reader.boolean,
              reader.cell, reader.string)
    for check in checks:
        if check == reader.string and isinstance(value, str):
            continue
        with pytest.raises(UserError) as info:
            check(value, "field")
        assert len(str(info.value)) < 120 and "\n" not in str(info.value)


def test_long_bad_values_are_cut_in_scenario_messages():
    message = scenario_error(SMALL.replace("horizon: 20", "horizon: '" + "y" * 100_000 + "'"),
                             r"^bad\.yaml: horizon: expected an integer, got 'yyy")
    assert len(message) < 120
    scenario_error(SMALL.replace("name: walker", "name: walker\n    " + "k" * 1000 + ": 1"),
                   r"^bad\.yaml: agents\[0\]\.'kkkk.*\.\.\.: unknown key")


def test_billion_laughs_is_refused_at_the_first_anchor():
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    lines += [f"{chr(98 + i)}: &{chr(98 + i)} [" + ",".join([f"*{chr(97 + i)}"] * 9) + "]"
              for i in range(9)]
    text = "\n".join(lines) + "\n"
    tracemalloc.start()
    try:
        scenario_error(text, r"^bad\.yaml: not valid YAML at line 1, column 4: anchors \(&name\) are not supported$")
        demo_error(text, r"^d\.yaml: not valid YAML or JSON at line 1, column 4: anchors")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 10 * 2**20


# --------------------------------------------------------------------------------------------
# 3. Limits, each checked before the work that grows with it


def test_limits_cover_every_bundled_and_generated_world():
    from learch.repro.families import FAMILIES, generate

    worlds = [load_scenario(p) for p in sorted(bundled_dir().glob("*.yaml"))]
    worlds += [parse_scenario(generate(family, 0, check=False), source=family) for family in FAMILIES]
    for s in worlds:
        assert s.width <= limits.MAX_WIDTH and s.height <= limits.MAX_HEIGHT
        assert len(s.agents) <= limits.MAX_AGENTS and s.horizon <= limits.MAX_HORIZON
        assert len(s.waypoints) <= limits.MAX_WAYPOINTS and len(s.starts) <= limits.MAX_STARTS
        assert all(len(a.motion.moves) <= limits.MAX_SCRIPT for a in s.agents if a.motion.kind == "script")
        assert len(s.name) <= limits.MAX_NAME


def test_the_largest_scenario_and_demonstration_within_the_limits_load(tmp_path):
    """The worst case within every limit loads, in little memory (its time: scripts/fuzz.py)."""
    text = fuzzing.worst_case_scenario()
    tracemalloc.start()
    try:
        scenario = parse_scenario(text, source="worst.yaml")
        demo = loads(dumps(fuzzing.worst_case_demonstration(scenario)), name="d.yaml",
                     scenarios=[scenario])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert (scenario.width, scenario.height, len(scenario.agents)) == (200, 200, 400)
    assert (scenario.horizon, len(scenario.waypoints), len(scenario.starts)) == (1000, 100, 1000)
    assert len(demo.commands) == 1000
    assert peak < 100 * 2**20  # about 70 MB: it grows with agents x ticks (400 x 1,000)


def test_horizon_beyond_the_limit_is_refused_before_the_scripts_are_replayed(monkeypatch):
    monkeypatch.setattr("learch.core.scenario.check_scripts",
                        lambda *a: pytest.fail("scripts replayed"))
    scenario_error(SMALL.replace("horizon: 20", "horizon: 1000000000000"),
                   r"^bad\.yaml: horizon: must be at most 1,000, got 1000000000000$")


@pytest.mark.parametrize("rows, columns, match", [
    (201, 5, r"^bad\.yaml: map: 201 rows, at most 200 \(docs/scenarios\.md, Limits\)$"),
    (3, 201, r"^bad\.yaml: map: a row of 201 cells, at most 200"),
    (5000, 5000, r"^bad\.yaml: file too large \(25,\d{3},\d{3} bytes, at most 1,000,000\)$"),
])
def test_maps_beyond_the_limit_are_refused_before_they_are_read(rows, columns, match):
    junk = "x" * columns  # unknown characters everywhere: the size is refused first
    text = "map: |\n" + "".join(f"  {junk}\n" for _ in range(rows)) + "robot: [0, 0]\nwaypoints: [[1, 1]]\n"
    scenario_error(text, match)


def junk(count: int) -> str:
    """A list of ``count`` entries that are not cells nor agents."""
    return "[" + ", ".join(["junk"] * count) + "]"


NO_AGENTS = SMALL.split("agents:")[0]


@pytest.mark.parametrize("text, match", [
    # The entries are junk: the count is refused before any entry is read.
    (NO_AGENTS + f"agents: {junk(401)}\n", r"^bad\.yaml: agents: 401 agents, at most 400 \("),
    (SMALL.replace("waypoints: [[5, 2]]", f"waypoints: {junk(101)}"),
     r"^bad\.yaml: waypoints: 101 waypoints, at most 100 \("),
    (SMALL.replace("robot: [0, 0]", f"starts: {junk(1001)}"), r"^bad\.yaml: starts: 1,001 starts, at most 1,000 \("),
    (SMALL.replace("moves: LR", "moves: " + "X" * 1001),
     r"^bad\.yaml: agents\[0\]\.motion\.moves: 1,001 move letters, at most 1,000 \("),
    (SMALL.replace("name: small", "name: " + "n" * 101), r"^bad\.yaml: name: 101 characters, at most 100$"),
    (SMALL.replace("name: walker", "name: " + "n" * 101),
     r"^bad\.yaml: agents\[0\]\.name: 101 characters, at most 100$"),
])
def test_counts_beyond_the_limits_are_refused_before_the_entries_are_read(text, match):
    scenario_error(text, match)


def test_a_file_too_large_on_disk_is_read_no_further(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_bytes(b"#" * (parsing.MAX_BYTES + 10))
    with pytest.raises(ScenarioError, match=r"big\.yaml: file too large \(more than 1,000,000 bytes\)$"):
        load_scenario(path)
    with pytest.raises(DemonstrationError, match=r"big\.yaml: file too large"):
        load_demonstration(path)


# --------------------------------------------------------------------------------------------
# 4. One safe parser: every exception of the parser is a one-line error naming the file

PARSER_CASES = {
    "!!float abc": "x: !!float abc\n",
    "huge integer": "horizon: " + "9" * 5000 + "\n",
    "!!timestamp 'nope'": "x: !!timestamp 'nope'\n",
    "2,000 nested lists": "x: " + "[" * 2000 + "]" * 2000 + "\n",
    "date out of range": "created: 9999-12-31T23:59:59-14:00\nx: !!timestamp 9999-12-31T23:59:59-14:00\n",
    "alias": "a: &x 1\nb: *x\n",
    "duplicate key": "map: a\nmap: b\n",
    "python tag": "x: !!python/object/apply:os.system ['true']\n",
    "two documents": "a: 1\n---\nb: 2\n",
    "control character": "a: \x00\n",
    "too many values": "a: [" + ", ".join(["1"] * 20_000) + "]\n",
    "hex integer": "a: 0x" + "f" * 40 + "\n",
}


@pytest.mark.parametrize("kind", sorted(PARSER_CASES))
def test_every_parser_problem_is_a_one_line_error(kind):
    text = PARSER_CASES[kind]
    scenario_error(text, r"^bad\.yaml: not valid YAML")
    demo_error(text, r"^d\.yaml: (not valid YAML or JSON|file is truncated)")
    with pytest.raises(UserError) as info:
        load_yaml(text, "f.yaml", UserError)
    assert str(info.value).startswith("f.yaml: not valid YAML") and "\n" not in str(info.value)


@pytest.mark.parametrize("text", ["created: 2024-13-45\n", "created: 9999-12-31T23:59:59-14:00\n"])
def test_dates_that_crashed_the_parser_read_as_strings(text):
    assert isinstance(parse_yaml(text)["created"], str)
    scenario_error(text, r"^bad\.yaml: created: unknown key")
    demo_error(text, r"^d\.yaml: format: missing$")


def test_plain_dates_read_as_strings_and_duplicates_are_named():
    assert parse_yaml("created: 2024-05-06T07:08:09+00:00\nday: 2024-13-45\n") == {
        "created": "2024-05-06T07:08:09+00:00", "day": "2024-13-45"}
    scenario_error(SMALL + "horizon: 30\n", r"^bad\.yaml: not valid YAML at line 13, column 1: duplicate key 'horizon'$")
    assert parse_yaml("<<: {a: 1}\n") == {"<<": {"a": 1}}  # no merge: an unknown key for a loader


def test_plain_yaml_values_are_read_as_pyyaml_reads_them():
    text = ("a: 1\nb: -2.5\nc: .inf\nd: ~\ne: yes\nf: 'q'\ng: [1, [2, {h: i}]]\nk: 0x1F\nl: 1_000\n"
            "m: |\n  ab\n  cd\n")
    import yaml

    assert parse_yaml(text) == yaml.safe_load(text)
    assert parse_yaml("") is None and parse_yaml("# only a comment\n") is None


def test_base_60_numbers_are_strings_not_yaml_1_1_integers():
    """PyYAML reads ``1:40`` as 100 (YAML 1.1); the loaders read a string, so ``horizon: 1:40``
    is refused by the field's check instead of meaning 100 ticks."""
    import yaml

    assert yaml.safe_load("h: 1:40\nf: 1:30.5\n") == {"h": 100, "f": 90.5}
    assert parse_yaml("h: 1:40\nf: 1:30.5\nt: '12:00'\n") == {"h": "1:40", "f": "1:30.5",
                                                                 "t": "12:00"}


@pytest.mark.parametrize("literal, refused", [
    ("9" * 30, False), ("-" + "9" * 30, False), ("+" + "9" * 30, False),
    ("9" * 31, True), ("-" + "9" * 31, True), ("+" + "9" * 32, True),
    ("0x" + "f" * 30, False), ("0x" + "f" * 31, True), ("9_999_" + "9" * 26, False),
])
def test_yaml_integers_have_at_most_30_digits_whatever_their_sign(literal, refused):
    """31- and 32-digit integers used to pass (the length limit counted a sign and a prefix
    that were not there)."""
    text = f"a: {literal}\n"
    if refused:
        with pytest.raises(Malformed, match="an integer of more than 30 digits"):
            parse_yaml(text)
    else:
        assert isinstance(parse_yaml(text)["a"], int)


@pytest.mark.parametrize("text, problem", [
    ('{"a": 1, "a": 2}', "duplicate key 'a'"),
    ('{"a": ' + "9" * 5000 + "}", "an integer of more than 30 digits"),
    ("[" * 100_000 + "]" * 100_000, "nested more than 50 levels deep"),
    ("[" * 51 + "]" * 51, "nested more than 50 levels deep"),
    ('{"a": [1, 2', "Expecting ',' delimiter"),
])
def test_json_problems_are_one_line_errors(text, problem):
    with pytest.raises(Malformed, match=re.escape(problem)):
        parse_json(text)
    with pytest.raises(UserError, match=r"^m\.json: not valid JSON") as info:
        load_json(text, "m.json")
    assert "\n" not in str(info.value)
    assert parse_json("[" * 50 + "]" * 50) is not None
    assert parse_json('{"a": [1, 2.5, NaN, "x", null, true]}')["a"][4] is None


def test_the_callers_error_class_and_the_file_size_limit():
    class ModelError(UserError):
        pass

    with pytest.raises(ModelError, match=r"^m\.json: file too large \(11 bytes, at most 10\)$"):
        load_json(b'{"a": 1234}', "m.json", ModelError, max_bytes=10)
    with pytest.raises(ModelError, match=r"^m\.json: not a UTF-8 text file$"):
        load_json(b"\xff\xfe{}", "m.json", ModelError)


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

