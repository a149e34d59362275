"""Every ticked model catches up with the saved demonstrations, and the Train panel says what
each saw (learch_app.trainer, learch_app.slots, learch_app.text; issue 18 item 3). Fake learners, no browser."""

from __future__ import annotations

import json

import pytest

from app_fakes import SCENARIO, expert_app_state, fake_trainer
from waiting import wait_for

from learch_app import text
from learch_app.store import AppState
from learch.expert.demonstrator import Demonstrator


@pytest.fixture
def trained(tmp_path):
    """Two expert demonstrations, N=1 and N=5 trained on them."""
    yield from expert_app_state(tmp_path)


def add_expert(state, seed):
    return state.save(Demonstrator().demonstrate(state.scenario(SCENARIO), seed=seed))


def by_n(state):
    return {s.n: s for s in state.trainer.status(SCENARIO)}


def saved_names(state):
    return sorted(e.name for e in state.entries(SCENARIO))


def instances(demos):
    return sum(len(d.commands) - d.instances_from for d in demos)


def test_a_model_ticked_again_catches_up(trained):
    trainer = trained.trainer
    trainer.set_steps([1])
    add_expert(trained, 2)
    add_expert(trained, 3)
    wait_for(trainer.idle)
    trainer.set_paused(True)
    trainer.set_steps([1, 5])
    status = by_n(trained)
    assert (status[1].demonstrations, status[1].saved, status[1].behind) == (4, 4, 0)
    assert (status[5].demonstrations, status[5].saved, status[5].behind) == (2, 4, 2)
    table = text.train_status(SCENARIO, list(status.values()), True)
    assert "behind by 2" in table and "2 of 4" in table and "4 of 4" in table
    trainer.set_paused(False)
    wait_for(trainer.idle)
    status = by_n(trained)
    for n in (1, 5):
        assert status[n].behind == 0 and sorted(status[n].seen) == saved_names(trained)
    assert "behind by" not in text.train_status(SCENARIO, list(status.values()), False)


def test_a_deleted_demonstration_leaves_every_model_and_the_count(trained):
    trainer = trained.trainer
    gone = trained.entries(SCENARIO)[0].name
    trained.delete(gone)
    status = by_n(trained)
    assert all((s.demonstrations, s.saved) == (1, 1) for s in status.values())  # at once
    wait_for(trainer.idle)
    kept = trained.demonstrations(SCENARIO)
    for n in (1, 5):
        slot = trainer._slots[(SCENARIO, n)]
        assert slot.seen == saved_names(trained)
        assert slot.model.instances == instances(kept)  # the deleted one's instances left
        path = trainer.models_dir / SCENARIO / f"learch-n{n}.json"
        assert json.loads(path.with_suffix(".state.json").read_text())["seen"] == \
            saved_names(trained)


def test_a_reupload_under_a_deleted_name_is_trained(trained):
    trainer = trained.trainer
    entry = trained.entries(SCENARIO)[0]
    content = trained.read(entry.name)
    trained.delete(entry.name)
    wait_for(trainer.idle)
    trainer.set_paused(True)
    again = trained.upload(entry.name, content)
    assert again.name == entry.name
    assert all((s.demonstrations, s.saved, s.behind) == (1, 2, 1)
               for s in by_n(trained).values())
    trainer.set_paused(False)
    wait_for(trainer.idle)
    for n in (1, 5):
        status = by_n(trained)[n]
        assert (status.demonstrations, status.saved, status.behind) == (2, 2, 0)
        slot = trainer._slots[(SCENARIO, n)]
        assert slot.model.instances == instances(trained.demonstrations(SCENARIO))


def test_a_file_deleted_while_no_server_ran_is_not_counted(trained):
    trainer = trained.trainer
    trainer.stop()
    entries = trained.entries(SCENARIO)
    again = fake_trainer(trainer.models_dir)
    again.load_saved(SCENARIO, {e.name: e.demo for e in entries[1:]})
    for status in again.status(SCENARIO):
        assert (status.demonstrations, status.saved, status.behind) == (1, 1, 0)
        assert status.seen == (entries[1].name,)
