"""Delete to a trash folder with Undo, and a duplicate upload refused (learch_app.store; issue 18
item 6, its simpler parts). Fake learners, no browser."""

from __future__ import annotations

import dataclasses

import pytest

from app_fakes import SCENARIO, expert_app_state, fake_trainer
from waiting import wait_for

from learch_app.errors import AppError, UploadError
from learch_app.store import AppState
from learch.demos import files as demos_io
from learch.expert.demonstrator import Demonstrator


@pytest.fixture
def state(tmp_path):
    yield from expert_app_state(tmp_path)


def status(state):
    return {s.n: s for s in state.trainer.status(SCENARIO)}


def test_delete_moves_to_the_trash_and_undo_brings_it_back(state):
    entry = state.entries(SCENARIO)[0]
    content = state.read(entry.name)
    trashed = state.delete(entry.name)
    assert trashed == state.trash_dir / entry.name and trashed.read_bytes() == content
    assert not (state.demos_dir / entry.name).exists()
    assert entry.name not in [e.name for e in state.entries()]
    assert entry.name not in [e.name for e in AppState(state.data_dir).entries()]  # at start
    wait_for(state.trainer.idle)
    restored = state.restore(trashed, entry.name)
    assert restored.name == entry.name and not trashed.exists()
    assert (state.demos_dir / entry.name).read_bytes() == content
    assert restored.demo.commands == entry.demo.commands
    wait_for(state.trainer.idle)
    assert all((s.demonstrations, s.saved, s.behind) == (2, 2, 0)
               for s in status(state).values())
    with pytest.raises(AppError, match="no longer in the trash"):
        state.restore(trashed, entry.name)


def test_a_name_taken_in_the_trash_gets_a_number(state):
    entry = state.entries(SCENARIO)[0]
    state.trash_dir.mkdir()
    (state.trash_dir / entry.name).write_text("an earlier delete")
    stem, suffix = entry.name.rsplit(".", 1)
    trashed = state.delete(entry.name)
    assert trashed.name == f"{stem}-2.{suffix}"
    assert (state.trash_dir / entry.name).read_text() == "an earlier delete"
    assert state.restore(trashed, entry.name).name == entry.name


def test_a_duplicate_upload_says_already_saved_and_is_not_trained_twice(state):
    entry = state.entries(SCENARIO)[0]
    content = state.read(entry.name)
    count = len(state.entries())
    wait_for(state.trainer.idle)
    with pytest.raises(UploadError, match=f"already saved as {entry.name}"):
        state.upload("copy.yaml", content)
    assert len(state.entries()) == count and not (state.demos_dir / "copy.yaml").exists()
    assert state.trainer.idle()  # nothing queued
    assert all(s.saved == count for s in status(state).values())


def test_the_same_commands_recorded_again_are_not_a_duplicate(state, tmp_path):
    entry = state.entries(SCENARIO)[0]
    again = dataclasses.replace(entry.demo, created="2030-01-02T03:04:05Z")  # another time
    path = demos_io.save_demonstration(again, tmp_path / "elsewhere")
    uploaded = state.upload(path.name, path.read_bytes())
    assert uploaded.name != entry.name
