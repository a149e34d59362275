"""The page rolls a bad correction back (docs/design.md §8; issue 16, item 2), without a browser.

A constructed case with the real trainer and the real learner (N=1 on ``simple-dynamic``, the
3x8 corridor whose 5 training starts the model trained on two expert demonstrations reaches):
the person takes over at tick 0 and drives ``stop`` 8 times. Weighed 25 times and trained with
the goal ``first`` (until the model takes the person's ``stop`` there; the page's ``fix`` goal
would stop as soon as the collision ahead at tick 2 is gone), that teaches the model to wait
at the start, so driven from the training starts it no longer reaches the
goal: the trainer rolls the correction back, the model acts as before, the page says how
many starts it broke, a restart does not bring it back, and **Keep correction** trains on it
anyway. A correction that follows the expert is checked and kept.
"""

from __future__ import annotations

import json
import time

import pytest

from learch_app import text
from learch_app.episodes.correct import CorrectEpisode, CorrectPhase
from learch_app.errors import RefusedCommand
from learch_app.policies import learch_key
from learch_app.slots import Verdict, read_rolled_back
from learch_app.store import AppState
from learch_app.trainer import Trainer, TrainSettings
from learch.expert.demonstrator import Demonstrator
from learch.teach.corrections import Validation, validate_on

SCENARIO = "simple-dynamic"
SETTINGS = TrainSettings(steps=(1,), initial_iter=4, iter_per_demo=2, batch=2,
                         correction_iter=20, correction_goal="first")


def wait_until(predicate, timeout=300.0, what="the trainer"):
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def open_state(data) -> AppState:
    state = AppState(data, trainer=Trainer(data / "models", SETTINGS))
    state.resume()
    return state


def expert_worlds(state):
    scenario = state.scenario(SCENARIO)
    return [w for seed in range(2)
            for w in Demonstrator().demonstrate(scenario, seed=seed).worlds()[:-1]]


@pytest.fixture
def trained(tmp_path):
    state = open_state(tmp_path / "data")
    for seed in range(2):
        state.save(Demonstrator().demonstrate(state.scenario(SCENARIO), seed=seed))
    state.trainer.start()
    wait_until(state.trainer.idle)
    yield state
    state.trainer.stop()


def correct_with(state, commands) -> CorrectEpisode:
    correct = CorrectEpisode(state, SCENARIO, key=learch_key(1))
    correct.take_over()
    for command in commands:
        correct.command(command)
    correct.hand_back()
    wait_until(correct.poll, what="retraining")
    return correct


def test_a_correction_that_breaks_the_training_starts_is_rolled_back(trained, tmp_path):
    scenario = trained.scenario(SCENARIO)
    before = trained.trainer.snapshot(SCENARIO, 1)
    assert all(ok for ok, _ in validate_on(before, [scenario]).runs)  # the case as built
    worlds = expert_worlds(trained)
    acts = [before.act(w) for w in worlds]

    correct = correct_with(trained, ["stop"] * 8)
    verdict = correct.view().verdict
    assert isinstance(verdict, Verdict) and verdict.rolled_back
    assert verdict.starts == len(scenario.starts) and verdict.broken >= 1
    name = verdict.name
    assert (trained.demos_dir / name).is_file()  # the file stays saved
    model = trained.trainer.snapshot(SCENARIO, 1)
    assert [model.act(w) for w in worlds] == acts  # the model is as before the correction
    assert all(ok for ok, _ in validate_on(model, [scenario]).runs)
    status = text.correct_status(correct.view())
    assert f"This correction broke {verdict.broken} of {verdict.starts} training start(s): " \
           f"rolled back" in status and "Keep correction" in status
    assert correct.view().fix is None and "rolled back" in text.correct_message(correct.message)
    state_file = trained.models_dir / SCENARIO / "learch-n1.state.json"
    wait_until(trained.trainer.idle)
    saved = json.loads(state_file.read_text())
    assert name not in saved["seen"] and read_rolled_back(state_file.read_text()) == [name]

    # a restart does not bring the rolled-back correction back into training
    trained.trainer.stop()
    again = open_state(tmp_path / "data")
    (slot,) = again.trainer.status(SCENARIO)
    assert slot.pending == 0 and name not in slot.seen and slot.demonstrations == 2
    assert [again.trainer.snapshot(SCENARIO, 1).act(w) for w in worlds] == acts

    # Keep correction: the person's call, trained on without the check
    again.trainer.start()
    try:
        kept = CorrectEpisode(again, SCENARIO, key=learch_key(1))
        with pytest.raises(RefusedCommand, match="rolled back"):
            kept.keep()
        correct.state = again  # the same page after the restart
        correct.keep()
        assert correct.phase is CorrectPhase.RETRAINING and correct.view().verdict is None
        wait_until(correct.poll, what="the kept correction")
        assert correct.view().verdict is None
        wait_until(again.trainer.idle)
        assert name in again.trainer.status(SCENARIO)[0].seen
        model = again.trainer.snapshot(SCENARIO, 1)
        assert model.act(worlds[0]) == "stop"  # it learned the correction after all
    finally:
        again.trainer.stop()


def test_a_correction_that_follows_the_expert_is_checked_and_kept(trained):
    scenario = trained.scenario(SCENARIO)
    # Correct starts at the scenario's first start (its default): the expert's way from there
    expert = Demonstrator().demonstrate(scenario, scenario.starts[0], seed=0).commands
    correct = correct_with(trained, expert[:3])
    assert correct.start == scenario.starts[0]
    verdict = correct.view().verdict
    assert verdict is not None and not verdict.rolled_back
    assert verdict.name in trained.trainer.status(SCENARIO)[0].seen
    assert "kept" in text.verdict_line(verdict)
    with pytest.raises(RefusedCommand, match="rolled back"):
        correct.keep()


def test_validation_counts_the_starts_broken():
    before = Validation(((True, 0), (True, 1), (False, 0)))
    assert Validation(((False, 0), (True, 1), (False, 0))).broken(before) == 1
    assert Validation(((True, 0), (True, 2), (True, 0))).broken(before) == 1
    assert Validation(((False, 0), (True, 1), (False, 0))).worse_than(before)
    assert not Validation(((True, 0), (True, 0), (False, 0))).worse_than(before)
    assert Validation(((True, 1), (True, 1), (False, 0))).worse_than(before)
