"""The upload gate reads a file once, with the loader's parser (learch_app.intake, learch_app.store.upload):
values one YAML reading accepts and another rejects never open a path the gate did not allow,
and the answer tells nothing about the server's files."""

from __future__ import annotations

import json
import re

import pytest
import yaml

from learch_app.errors import UploadError
from learch_app.store import AppState
from learch.demos import files as demos_io
from learch.expert.demonstrator import Demonstrator

SCENARIO = "simple-dynamic"
NEUTRAL = re.escape("scenario_path: refused (an uploaded demonstration may name a bundled "
                    "scenario or a scenario file in the app's data folder)")

# Values the loader's parser reads as plain strings that PyYAML's SafeLoader refuses (an
# impossible date; a lone "=", YAML 1.1's value key): the readings once disagreed here.
DIFFERENTIALS = {
    "created": "2024-02-30",
    "scenario_hash": "=",
}


@pytest.fixture
def state(tmp_path):
    return AppState(tmp_path / "data")


@pytest.fixture
def secret(tmp_path):
    """A server file outside the data folder whose first line the answer must never quote."""
    path = tmp_path / "secret.txt"
    path.write_text("TOP-SECRET first line\n")
    return path


def naming(state, path, field: str | None = None, *, fmt: str = "yaml") -> bytes:
    """A real demonstration file naming ``path`` as its scenario file, with the field
    ``field`` (if any) set to the value two YAML readings disagree on, unquoted."""
    demo = Demonstrator().demonstrate(state.scenario(SCENARIO), seed=0)
    doc = demos_io.demonstration_to_dict(demo)
    doc.update(scenario="not-bundled", scenario_path=str(path))
    lines = [f"{key}: {json.dumps(value)}" for key, value in doc.items()]
    text = "\n".join(lines) + "\n"
    if field is not None:
        text = re.sub(rf"^{field}: .*$", f"{field}: {DIFFERENTIALS[field]}", text, flags=re.M)
    return text.encode()


@pytest.mark.parametrize("field", sorted(DIFFERENTIALS))
def test_the_values_are_differentials_indeed(state, secret, field):
    # The premise of the next tests: PyYAML's safe loader refuses the file, the loader's
    # parser reads it (so a gate using the first reading would be skipped).
    data = naming(state, secret, field)
    with pytest.raises((yaml.YAMLError, ValueError)):  # the date: ValueError from datetime
        yaml.safe_load(data)
    doc, _ = demos_io.read_document(data, "d.yaml")
    assert doc[field] == DIFFERENTIALS[field] and doc["scenario_path"] == str(secret)


@pytest.mark.parametrize("field", [None, *sorted(DIFFERENTIALS)])
@pytest.mark.parametrize("target", ["SECRET", "MISSING", "/etc/passwd", "/etc", "/dev/zero"])
def test_an_upload_naming_a_server_file_is_refused_in_one_neutral_line(state, secret, tmp_path,
                                                                        monkeypatch, field, target):
    path = {"SECRET": secret, "MISSING": tmp_path / "missing.yaml"}.get(target, target)
    opened = []
    real = demos_io.demonstration_from_dict

    def spy(doc, *args, **kwargs):
        opened.append(kwargs.get("scenario_folders"))
        return real(doc, *args, **kwargs)

    monkeypatch.setattr(demos_io, "demonstration_from_dict", spy)
    with pytest.raises(UploadError) as info:
        state.upload("d.yaml", naming(state, path, field))
    message = str(info.value)
    assert re.fullmatch(rf"d\.yaml: {NEUTRAL}", message), message
    assert "SECRET" not in message and str(path) not in message
    assert opened == []  # refused by the gate, before the loader
    assert state.entries() == []


def test_missing_and_existing_paths_read_the_same(state, secret, tmp_path):
    answers = set()
    for path in (secret, tmp_path / "missing.yaml", "/etc/passwd"):
        for field in DIFFERENTIALS:
            with pytest.raises(UploadError) as info:
                state.upload("d.yaml", naming(state, path, field))
            answers.add(str(info.value))
    assert len(answers) == 1


def test_a_file_the_loader_s_parser_refuses_is_refused_never_waved_through(state, secret):
    data = naming(state, secret) + b"commands: [unclosed\n"
    with pytest.raises(UploadError, match=r"^d\.yaml: ") as info:
        state.upload("d.yaml", data)
    assert "SECRET" not in str(info.value) and str(secret) not in str(info.value)


def test_the_loader_refuses_a_server_path_whoever_calls_it(state, secret):
    # The restriction is the loader's default, not only the gate's: a caller that forgets to
    # pass folders still cannot be made to read a server file.
    for field in (None, "scenario_hash"):  # (the impossible date is refused as a date first)
        data = naming(state, secret, field)
        with pytest.raises(demos_io.DemonstrationError) as info:
            demos_io.loads(data, name="d.yaml")
        assert str(info.value) == f"d.yaml: scenario_path: {demos_io.REFUSED_PATH}"


def test_a_good_upload_still_saves_and_loads(state):
    demo = Demonstrator().demonstrate(state.scenario(SCENARIO), seed=1)
    entry = state.upload("good.yaml", demos_io.dumps(demo))
    assert entry.demo.commands == demo.commands
    assert [e.name for e in AppState(state.data_dir).entries()] == [entry.name]


@pytest.mark.parametrize("name", ["x.YAML", "x.Yml", "x.JSON"])
def test_an_upload_with_a_capitalised_suffix_is_saved_and_listed(state, name):
    """``x.YAML`` used to be refused by the suffix check (and would not have been listed)."""
    demo = Demonstrator().demonstrate(state.scenario(SCENARIO), seed=0)
    content = demos_io.dumps(demo, fmt="json" if name.lower().endswith(".json") else "yaml")
    entry = state.upload(name, content)
    assert entry.name in [e.name for e in state.entries()]
    assert demos_io.load_folder(state.demos_dir)


def test_a_symbolic_link_in_the_data_folder_is_not_read(tmp_path, secret):
    """A link among the saved demonstrations would show a line of its target to every tab: it
    is named and left unread."""
    data = tmp_path / "linked"
    (AppState(data).demos_dir / "x.yaml").symlink_to(secret)
    state = AppState(data)
    assert state.entries() == []
    assert state.warnings == ["x.yaml: a symbolic link, not read (the data folder holds the "
                              "app's own files only)"]
    assert "TOP-SECRET" not in " ".join(state.warnings)
