"""Demonstration files (docs/design.md §4): round trip, atomic writes, every corruption case."""

from __future__ import annotations

import hashlib
import json
import os
import re
import textwrap
from pathlib import Path

import pytest

import learch.core.fileio as fileio
import yaml

from learch.demos import files as demos_module
from learch.expert.demonstrator import Demonstrator
from learch.demos.files import (
    Demonstration,
    DemonstrationError,
    demonstration_from_dict,
    demonstration_to_dict,
    dumps,
    load_demonstration,
    load_folder,
    loads,
    save_demonstration,
)
from learch.core.errors import UserError
from learch.core.scenario import load_scenario

CREATED = "2024-05-06T07:08:09+00:00"


@pytest.fixture(scope="module")
def complex_demo() -> Demonstration:
    return Demonstrator("smooth", noise=0.1).demonstrate(
        load_scenario("complex"), seed=4, created=CREATED
    )


@pytest.fixture(scope="module")
def small_demo() -> Demonstration:
    return Demonstrator("direct").demonstrate(
        load_scenario("simple-dynamic"), seed=2, created=CREATED
    )


def keys(demo):
    return [w.key() for w in demo.worlds()]


def test_round_trip(tmp_path, complex_demo):
    path = save_demonstration(complex_demo, tmp_path)
    assert path.parent == tmp_path and path.suffix == ".yaml"
    assert path.name.startswith("complex-expert-smooth-20240506T070809Z-")
    loaded = load_demonstration(path)
    assert loaded == complex_demo
    assert keys(loaded) == keys(complex_demo)
    assert [w.collisions for w in loaded.worlds()] == [w.collisions for w in complex_demo.worlds()]


def test_file_holds_the_documented_fields(tmp_path, complex_demo):
    doc = yaml.safe_load(save_demonstration(complex_demo, tmp_path).read_text())
    assert list(doc) == list(demos_module.FIELDS)
    assert doc["scenario_hash"] == complex_demo.scenario.content_hash
    assert doc["scenario_path"] is None  # bundled
    assert doc["seed"] == 4 and doc["source"] == "expert:smooth"
    assert len(doc["commands"]) == doc["ticks"] == len(complex_demo)
    final = complex_demo.worlds()[-1]
    assert doc["final"] == {"robot": list(final.robot), "waypoint_index": 6, "collisions": 0}


def test_json_round_trip_and_bytes(tmp_path, small_demo):
    path = save_demonstration(small_demo, tmp_path, fmt="json")
    assert path.suffix == ".json"
    assert json.loads(path.read_text()) == demonstration_to_dict(small_demo)  # really JSON
    assert load_demonstration(path) == small_demo
    assert loads(dumps(small_demo)) == small_demo
    assert demonstration_from_dict(demonstration_to_dict(small_demo)) == small_demo


def test_correction_fields_survive(tmp_path, small_demo):
    correction = Demonstration(
        scenario=small_demo.scenario, start=small_demo.start, commands=small_demo.commands,
        source="correction", seed=None, created=CREATED, instances_from=3,
    )
    loaded = load_demonstration(save_demonstration(correction, tmp_path))
    assert loaded == correction and loaded.instances_from == 3 and loaded.seed is None


def test_two_saves_make_two_files(tmp_path, small_demo):
    first = save_demonstration(small_demo, tmp_path)
    second = save_demonstration(small_demo, tmp_path)
    assert first != second and first.exists() and second.exists()


def test_scenario_file_outside_the_bundle(tmp_path):
    scenario_file = tmp_path / "corridor.yaml"
    scenario_file.write_text(textwrap.dedent(
        """
        name: corridor
        map: |
          ......
        robot: [0, 0]
        waypoints: [[5, 0]]
        horizon: 10
        """
    ))
    demo = Demonstrator().demonstrate(load_scenario(scenario_file), created=CREATED)
    path = save_demonstration(demo, tmp_path / "demos")
    doc = yaml.safe_load(path.read_text())
    assert doc["scenario_path"] == str(scenario_file.resolve())
    assert load_demonstration(path, scenario_folders=[tmp_path]) == demo
    # Edit the scenario: the demonstration no longer matches it.
    scenario_file.write_text(scenario_file.read_text().replace("horizon: 10", "horizon: 11"))
    with pytest.raises(DemonstrationError, match=r"scenario_hash: scenario 'corridor' .*changed"):
        load_demonstration(path, scenario_folders=[tmp_path])


def test_scenarios_given_by_the_caller(small_demo):
    other = load_scenario("simple-dynamic")
    loaded = loads(dumps(small_demo), scenarios=[other])
    assert loaded.scenario is other
    loaded = loads(dumps(small_demo), scenarios={"simple-dynamic": other})
    assert loaded.scenario is other


def edit(text: str, field: str, value: str) -> str:
    return re.sub(rf"^{field}: .*$", f"{field}: {value}", text, count=1, flags=re.M)


@pytest.mark.parametrize("change, match", [
    (lambda t: "format: [1, 2\nbroken: {\n\n", "not valid YAML or JSON at line"),
    (lambda t: "just some text\n", "not a demonstration"),
    (lambda t: "", "empty file"),
    (lambda t: re.sub(r"^seed: .*\n", "", t, flags=re.M), "seed: missing"),
    (lambda t: t + "colour: blue\n", "colour: unknown field"),
    (lambda t: edit(t, "commands", '"UUXU"'), "commands: bad command letter 'X' at tick 2"),
    (lambda t: re.sub(r'^commands: ".', 'commands: "D', t, flags=re.M),
     r"commands: invalid command 'down' at tick 0 \(robot at \[\d+, \d+\]; valid: "),
    (lambda t: edit(t, "scenario_hash", '"' + "0" * 64 + '"'),
     "scenario_hash: scenario 'simple-dynamic' .*has changed"),
    (lambda t: edit(t, "scenario", '"no-such-scenario"'),
     "scenario: unknown scenario 'no-such-scenario'"),
    (lambda t: edit(t, "scenario_path", '"/nowhere/x.yaml"').replace(
        '"simple-dynamic"', '"nowhere"'), "scenario_path: not a scenario this loader may read"),
    (lambda t: edit(t, "final", "{robot: [0, 0], waypoint_index: 1, collisions: 0}"),
     "final: replay ends with robot"),
    (lambda t: edit(t, "ticks", "3"), "ticks: 3 recorded but commands has"),
    (lambda t: edit(t, "version", "7"), "version: unsupported version 7"),
    (lambda t: edit(t, "start", "[9, 9]"), "start: .*off the map"),
    (lambda t: edit(t, "source", '"robot"'), "source: expected human, expert:<style>"),
    (lambda t: edit(t, "created", '"yesterday"'), "created: not an ISO 8601 time"),
])
def test_corrupt_files_name_file_and_field(tmp_path, small_demo, change, match):
    path = save_demonstration(small_demo, tmp_path)
    path.write_text(change(path.read_text()))
    with pytest.raises(DemonstrationError, match=match) as info:
        load_demonstration(path)
    message = str(info.value)
    assert message.startswith(str(path)) and "\n" not in message
    assert isinstance(info.value, UserError)


@pytest.mark.parametrize("fraction", [0.1, 0.35, 0.5, 0.75, 0.9, 0.99])
def test_truncated_file(tmp_path, complex_demo, fraction):
    path = save_demonstration(complex_demo, tmp_path)
    data = path.read_bytes()
    cut = int(len(data) * fraction)
    path.write_bytes(data[:cut].rstrip(b"\n"))
    with pytest.raises(DemonstrationError, match=rf"^{re.escape(str(path))}: file is truncated"):
        load_demonstration(path)


def test_not_text(tmp_path):
    path = tmp_path / "binary.yaml"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(DemonstrationError, match="binary.yaml: not a text file"):
        load_demonstration(path)


def test_load_folder_skips_bad_files_with_one_warning_each(tmp_path, small_demo, complex_demo):
    good = [save_demonstration(small_demo, tmp_path), save_demonstration(complex_demo, tmp_path)]
    (tmp_path / "a-truncated.yaml").write_bytes(good[1].read_bytes()[:150])
    (tmp_path / "b-edited.yaml").write_text(
        edit(good[0].read_text(), "scenario_hash", '"' + "1" * 64 + '"'))
    (tmp_path / "notes.txt").write_text("not a demonstration, ignored")
    (tmp_path / ".partial.yaml.tmp").write_text("a temporary file, ignored")
    loaded, warnings = load_folder(tmp_path)
    assert sorted(len(d) for d in loaded) == sorted(len(d) for d in (small_demo, complex_demo))
    assert len(warnings) == 2
    assert any("a-truncated.yaml" in w and "truncated" in w for w in warnings)
    assert any("b-edited.yaml" in w and "scenario_hash" in w for w in warnings)


def test_load_folder_of_a_missing_folder_is_empty(tmp_path):
    assert load_folder(tmp_path / "nothing-yet") == ([], [])


def test_interrupted_write_leaves_no_file(tmp_path, small_demo, monkeypatch):
    save_demonstration(small_demo, tmp_path)
    before = sorted(os.listdir(tmp_path))

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(fileio.os, "replace", broken_replace)
    with pytest.raises(DemonstrationError, match="cannot write file: No space left on device"):
        save_demonstration(small_demo, tmp_path)
    assert sorted(os.listdir(tmp_path)) == before


def test_save_into_a_file_is_an_error(tmp_path, small_demo):
    target = tmp_path / "file"
    target.write_text("x")
    with pytest.raises(DemonstrationError, match="file: not a folder"):
        save_demonstration(small_demo, target)


def test_demonstrations_record_replayable_worlds(tmp_path, small_demo):
    worlds = small_demo.worlds()
    assert len(worlds) == len(small_demo) + 1 and worlds[-1].done
    assert worlds[-1].robot == small_demo.scenario.waypoints[-1]
    # The scenario is the bundled file, which loads back as the same scenario.
    source = Path(small_demo.scenario.source)
    assert source.is_file() and source.name == "simple-dynamic.yaml"
    assert load_scenario(source).content_hash == small_demo.scenario.content_hash
    path = save_demonstration(small_demo, tmp_path)
    assert re.fullmatch(r"simple-dynamic-expert-direct-20240506T070809Z-[0-9a-f]{8}\.yaml", path.name)
    assert path.name.split("-")[-1] == hashlib.sha256(path.read_bytes()).hexdigest()[:8] + ".yaml"
    assert [w.key() for w in load_demonstration(path).worlds()] == [w.key() for w in worlds]


# --------------------------------------------------------------------------------------------
# Version 2: who drove which ticks, why a correction started, how the episode ends, a label


def version_one_text(demo: Demonstration) -> str:
    """The file the previous format wrote for ``demo`` (version 1, no teacher fields)."""
    doc = demonstration_to_dict(demo)
    lines = [f"{key}: {json.dumps(value)}" for key, value in doc.items()
             if key in demos_module.FIELDS_V1]
    return "\n".join(lines).replace("version: 2", "version: 1") + "\n"


def test_a_version_one_file_still_loads_with_the_teacher_fields_defaulted(tmp_path, complex_demo):
    path = tmp_path / "old.yaml"
    path.write_text(version_one_text(complex_demo))
    loaded = load_demonstration(path)
    assert loaded == complex_demo
    assert loaded.teacher_ticks == len(complex_demo) and loaded.label is None


def test_a_version_one_file_with_a_version_two_field_is_refused(tmp_path, complex_demo):
    path = tmp_path / "mixed.yaml"
    path.write_text(version_one_text(complex_demo) + "label: good\n")
    with pytest.raises(DemonstrationError, match="label: unknown field"):
        load_demonstration(path)


def test_a_correction_records_its_take_over_hand_back_reason_and_outcome(tmp_path, complex_demo):
    correction = Demonstration(complex_demo.scenario, complex_demo.start, complex_demo.commands[:30],
                               source="correction", created=CREATED, instances_from=18,
                               handback=30, takeover_reason="asked:no-safe-plan", label="review")
    doc = yaml.safe_load(save_demonstration(correction, tmp_path).read_text())
    assert (doc["handback"], doc["teacher_ticks"], doc["takeover_reason"]) == (30, 12, "asked:no-safe-plan")
    assert doc["outcome"] == "unfinished" and doc["label"] == "review"
    assert doc["version"] == 2 and list(doc)[-1] == "outcome"
    assert loads(dumps(correction)) == correction
    assert yaml.safe_load(save_demonstration(complex_demo, tmp_path).read_text())["outcome"] == "success"


@pytest.mark.parametrize("field, value, match", [
    ("teacher_ticks", "3", "teacher_ticks: 3 recorded but the teacher drove"),
    ("handback", "9999", "handback: 9999 is beyond"),
    ("takeover_reason", '"bored"', "takeover_reason: expected chosen or asked:<reason>"),
    ("takeover_reason", '"asked:"', "takeover_reason: expected chosen or asked:<reason>"),
    ("outcome", '"failure"', "outcome: the file says failure, the replay ends in success"),
    ("outcome", '"won"', "outcome: expected one of success, failure, unfinished"),
    ("label", '"great"', "label: expected one of good, bad, review or null"),
])
def test_bad_version_two_fields_name_file_and_field(tmp_path, complex_demo, field, value, match):
    path = save_demonstration(complex_demo, tmp_path)
    path.write_text(edit(path.read_text(), field, value))
    with pytest.raises(DemonstrationError, match=rf"^{re.escape(str(path))}: {match}"):
        load_demonstration(path)
