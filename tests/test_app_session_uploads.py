"""Uploads and saved files the app refuses or sets aside, without a browser (learch_app.store,
learch_app.intake, learch_app.trainer)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from app_stubs import endless_demonstration

from learch_app.errors import UploadError
from learch_app.store import AppState
from learch.demos import files as demos_io
from learch.expert.demonstrator import Demonstrator


from app_fakes import SCENARIO, fake_trainer, state, trained


# ------------------------------------------------------------------------------ hardening


@pytest.fixture
def no_replay(monkeypatch):
    """The demonstration loader's replay and scenario resolution fail the test if reached."""
    import learch.demos.checks as checks

    def forbidden(*args, **kwargs):
        raise AssertionError("the loader was reached")

    monkeypatch.setattr(checks, "step", forbidden)
    monkeypatch.setattr(checks, "load_scenario", forbidden)


def test_upload_longer_than_the_horizon_is_refused_before_any_replay(state, no_replay):
    scenario = state.scenario(SCENARIO)
    data = endless_demonstration(scenario, 2_000)
    with pytest.raises(UploadError, match=r"endless.json: commands: 2000 commands, more than "
                                          r"the horizon of scenario 'simple-dynamic' \(30"):
        state.upload("endless.json", data)
    assert state.entries() == [] and not list(state.demos_dir.iterdir())


def test_upload_of_exactly_the_horizon_is_accepted(state):
    scenario = state.scenario(SCENARIO)
    entry = state.upload("full.json", endless_demonstration(scenario, scenario.horizon))
    assert len(entry.demo.commands) == scenario.horizon


def test_saved_file_longer_than_the_horizon_is_set_aside_at_start(state, no_replay):
    scenario = state.scenario(SCENARIO)
    (state.demos_dir / "endless.json").write_bytes(endless_demonstration(scenario, 2_000))
    again = AppState(state.data_dir)
    assert again.entries() == []
    assert not (state.demos_dir / "endless.json").exists()
    (aside,) = [p.name for p in state.demos_dir.iterdir()]
    assert aside.startswith("endless.json.bad-")
    assert len(again.warnings) == 1 and "2000 commands" in again.warnings[0]
    assert aside in again.warnings[0]
    assert AppState(state.data_dir).warnings == []  # set aside: the next start is clean


def _named_scenario(state, name: str, path) -> bytes:
    """A real demonstration file whose ``scenario`` is ``name`` and ``scenario_path`` is
    ``path``."""
    demo = Demonstrator().demonstrate(state.scenario(SCENARIO), seed=0)
    doc = demos_io.demonstration_to_dict(demo)
    doc.update(scenario=name, scenario_path=path)
    return (json.dumps(doc) + "\n").encode("utf-8")


def _outside_paths(tmp_path, state):
    secret = tmp_path / "secret.yaml"
    secret.write_text((Path(state.scenario(SCENARIO).source).read_text()
                       .replace("simple-dynamic", "secret-name")))
    link = state.data_dir / "link.yaml"
    link.symlink_to(secret)
    return {
        "an existing file": "/etc/passwd",
        "a missing file": "/nonexistent/learch/x.yaml",
        "a valid scenario outside": str(secret),
        "a link out of the data folder": str(link),
        "a way out of the data folder": str(state.data_dir / ".." / "secret.yaml"),
        "a folder": str(tmp_path),
        "a very long path": "/" + "a" * 5000,
        "not a string": 7,
    }


def test_upload_naming_a_path_outside_is_refused_with_one_message(state, tmp_path, no_replay):
    messages = set()
    for what, path in _outside_paths(tmp_path, state).items():
        with pytest.raises(UploadError) as refused:
            state.upload("mine.json", _named_scenario(state, "mine", path))
        message = str(refused.value)
        assert "secret" not in message and "passwd" not in message, what
        messages.add(message)
    assert messages == {"mine.json: scenario_path: refused (an uploaded demonstration may "
                        "name a bundled scenario or a scenario file in the app's data folder)"}
    assert state.entries() == []


def test_upload_may_name_a_scenario_file_in_the_data_folder(state):
    from learch.core.scenario import load_scenario

    folder = state.data_dir / "scenarios"
    folder.mkdir()
    text = Path(state.scenario(SCENARIO).source).read_text().replace(
        "simple-dynamic", "mine")
    (folder / "mine.yaml").write_text(text)
    scenario = load_scenario(folder / "mine.yaml")
    demo = Demonstrator().demonstrate(scenario, seed=0)
    entry = state.upload("mine.yaml", demos_io.dumps(demo))
    assert entry.scenario == "mine" and entry.demo.commands == demo.commands
    assert [e.name for e in AppState(state.data_dir).entries()] == [entry.name]


def test_upload_of_a_scenario_file_says_so(state):
    source = Path(state.scenario(SCENARIO).source)
    with pytest.raises(UploadError, match="simple-dynamic.yaml: this is a scenario file, not "
                                          "a demonstration"):
        state.upload(source.name, source.read_bytes())


@pytest.mark.parametrize("content", [
    "[1, 2]", '{"seen": 5}', '{"seen": [1, 2]}', '{"history": [1]}',
    '{"history": [{"n_instances": "many"}]}', '{"history": [{"seconds": NaN}]}',
    '{"seen": [], "history": {"a": 1}}', "[" * 5000 + "]" * 5000,
], ids=["list", "seen-int", "seen-ints", "history-int", "history-text", "nan", "history-map",
        "deep"])
def test_a_malformed_state_file_is_set_aside_and_the_model_trains_afresh(
        trained, caplog, content):
    import logging

    models = trained.models_dir / SCENARIO
    state_file = models / "learch-n1.state.json"
    state_file.write_text(content)
    again = fake_trainer(trained.models_dir)
    with caplog.at_level(logging.WARNING, logger="learch_app.trainer"):
        again.load_saved(SCENARIO, {e.name: e.demo for e in trained.entries()})
    resumed = {s.n: s for s in again.status(SCENARIO)}
    assert resumed[1].iterations == 0 and resumed[1].pending == 2  # afresh
    assert resumed[5].iterations > 0 and resumed[5].pending == 0  # untouched
    assert not state_file.exists()
    assert len(list(models.glob("learch-n1.state.json.bad-*"))) == 1
    assert any("learch-n1.state.json" in r.getMessage() and "set aside" in r.getMessage()
               for r in caplog.records)


@pytest.fixture
def no_loader(monkeypatch):
    """The demonstration loader fails the test if it is reached at all."""
    def forbidden(*args, **kwargs):
        raise AssertionError("the loader was reached")

    monkeypatch.setattr(demos_io, "loads", forbidden)


def test_a_large_upload_reaches_no_loader(state, no_loader):
    demo = Demonstrator().demonstrate(state.scenario(SCENARIO), seed=0)
    padded = demos_io.dumps(demo) + b"# padding\n" * 10_000
    with pytest.raises(UploadError, match=r"big.yaml: file too large for a demonstration of "
                                          r"scenario 'simple-dynamic' \(100\d+ bytes, at most "
                                          r"4126\)"):
        state.upload("big.yaml", padded)
    junk = b"[" + b"1, " * 80_000 + b"\n"  # not a mapping: the one (bounded) reading refuses it
    with pytest.raises(UploadError, match=r"junk.yaml: not valid YAML or JSON.*more than 10,000 values"):
        state.upload("junk.yaml", junk)
    with pytest.raises(UploadError, match=r"huge.yaml: file too large \(900002 bytes, at most "
                                          r"262144\)"):
        state.upload("huge.yaml", b"[" + b"1, " * 300_000 + b"\n")
    assert state.entries() == []
