"""The app's trainer with the real learner (learch.learn.Learch, not a fake): a restart
resumes from the saved files, and a correction changes the model's command (docs/design.md §3, §6).

Small settings (batches of 2 iterations on the 3x8 world) keep each test to a few seconds.
"""

from __future__ import annotations

import json

import pytest

from waiting import wait_for
from learch_app.episodes.correct import CorrectEpisode, CorrectPhase
from learch_app.episodes.demonstrate import DemonstrateEpisode
from learch_app.policies import learch_key
from learch_app.store import AppState
from learch_app.trainer import Trainer, TrainSettings
from learch_app.text import correct_message
from learch.expert.demonstrator import Demonstrator
from learch.learn import Learch
from learch.core.world import valid_commands

SCENARIO = "simple-dynamic"
# The goal ``first``: these tests check the command at the take-over tick (tests/test_fix_goal.py
# checks the page's default, ``fix``).
SETTINGS = TrainSettings(steps=(1,), initial_iter=4, iter_per_demo=2, batch=2,
                         correction_iter=40, correction_goal="first")


def open_state(data) -> AppState:
    """What the app does at start: the store on the data folder, the saved models resumed."""
    state = AppState(data, trainer=Trainer(data / "models", SETTINGS))
    state.resume()
    return state


def iterations(state) -> int:
    (status,) = state.trainer.status(SCENARIO)
    return status.iterations


def expert_worlds(state):
    scenario = state.scenario(SCENARIO)
    return [w for seed in range(3)
            for w in Demonstrator().demonstrate(scenario, seed=seed).worlds()[:-1]]


def test_restart_resumes_the_saved_model_and_trains_on(tmp_path):
    data = tmp_path / "data"
    state = open_state(data)
    for seed in range(2):
        state.save(Demonstrator().demonstrate(state.scenario(SCENARIO), seed=seed))
    state.trainer.start()
    wait_for(state.trainer.idle, 120, "the trainer")
    state.trainer.stop()
    first = state.trainer.snapshot(SCENARIO, 1)
    assert isinstance(first, Learch) and iterations(state) >= SETTINGS.initial_iter
    worlds = expert_worlds(state)
    counts = [iterations(state)]

    for restart in range(2):
        state = open_state(data)
        loaded = state.trainer.snapshot(SCENARIO, 1)
        # before any training: the saved model, its history and the demonstrations it saw
        assert isinstance(loaded, Learch)
        assert [loaded.act(w) for w in worlds] == [first.act(w) for w in worlds]
        assert iterations(state) == counts[-1] == len(loaded.history_)
        assert state.trainer.status(SCENARIO)[0].demonstrations == 2 + restart
        # a new demonstration joins; training goes on from the loaded model
        episode = DemonstrateEpisode(state, SCENARIO, seed=restart)
        for command in ("up", "up", "up"):
            episode.command(command)
        episode.finish()
        state.trainer.start()
        wait_for(state.trainer.idle, 120, "the trainer")
        state.trainer.stop()
        first = state.trainer.snapshot(SCENARIO, 1)
        counts.append(iterations(state))
        assert counts[-1] > counts[-2]
        assert len(first.history_) == counts[-1]  # continued: the old iterations are kept
        saved = json.loads((state.models_dir / SCENARIO / "learch-n1.state.json").read_text())
        assert sorted(saved["seen"]) == sorted(e.name for e in state.entries())


@pytest.fixture
def trained(tmp_path):
    state = open_state(tmp_path / "data")
    for seed in range(2):
        state.save(Demonstrator().demonstrate(state.scenario(SCENARIO), seed=seed))
    state.trainer.start()
    wait_for(state.trainer.idle, 120, "the trainer")
    yield state
    state.trainer.stop()


def test_correction_changes_the_command_at_the_take_over_tick(trained):
    correct = CorrectEpisode(trained, SCENARIO, key=learch_key(1))
    correct.step()
    correct.step()
    correct.take_over()
    before = correct.before
    world = correct.world
    assert trained.trainer.snapshot(SCENARIO, 1).act(world) == before
    plan = trained.trainer.snapshot(SCENARIO, 1).plan(world)
    safe = {seq[0] for (seq, _), hits in zip(plan.candidates, plan.collisions) if hits == 0}
    # a command the safety shield lets the policy take (it never takes a colliding one)
    human = next(c for c in valid_commands(world) if c != before and c in safe)
    correct.command(human)
    correct.hand_back()
    assert correct.phase is CorrectPhase.RETRAINING
    wait_for(correct.poll, 120, "retraining")
    assert correct.retrained.before == before and correct.retrained.after == human
    assert correct.policy.act(world) == human  # the snapshot the page now drives with
    assert "its command changed" in correct_message(correct.message)
    assert correct.world == world
    correct.step()  # the retrained model drives on from the take-over tick
    assert correct.commands[2] == human
