"""Bad input to the file loaders: one-line errors naming file and field, limits checked before
the work that grows with them, one safe parser for YAML and JSON, restricted scenario paths."""

from __future__ import annotations

import re
import tracemalloc

import pytest

import fuzzing
from hardening_cases import SMALL, demo_error, scenario_error, stops
from learch.core import limits, parsing
from learch.core.errors import SHORT, UserError, short
from learch.core.fields import FieldReader
from learch.core.parsing import Malformed, load_json, load_yaml, parse_json, parse_yaml
from learch.core.scenario import ScenarioError, bundled_dir, load_scenario, parse_scenario
from learch.demos import checks as demo_checks
from learch.demos.files import DemonstrationError, dumps, load_demonstration, loads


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


def test_a_missing_file_is_one_line_naming_it_and_what_it_should_be(tmp_path):
    """The reader checks existence once (learch.core.parsing.read_limited): its callers check
    nothing first and still say what was missing."""
    from learch.learn.model_file import ModelError, read_document
    from learch.sweep.spec import SpecError, load_spec

    missing = tmp_path / "gone.json"
    with pytest.raises(UserError, match=rf"^{re.escape(str(missing))}: no such file$"):
        parsing.read_limited(missing)
    with pytest.raises(ModelError, match=rf"^{re.escape(str(missing))}: no such model file$"):
        read_document(missing)
    with pytest.raises(SpecError, match=rf"^{re.escape(str(missing))}: no such spec file$"):
        load_spec(missing)
    with pytest.raises(DemonstrationError, match=r"gone\.json: no such file$"):
        load_demonstration(missing)
    folder = tmp_path / "a-folder"
    folder.mkdir()
    with pytest.raises(UserError, match=r"a-folder: cannot read file: Is a directory$"):
        parsing.read_limited(folder)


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
