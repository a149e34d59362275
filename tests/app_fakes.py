"""Fake learners and trainers for the app's tests without a browser: the trainer's threads and
files are real, the models are tables (fast) or slow tables, so a test says what a model does."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from waiting import wait_for

from learch_app.store import AppState
from learch_app.trainer import Trainer, TrainSettings
from learch.expert.demonstrator import Demonstrator
from learch.core.world import valid_commands




SCENARIO = "simple-dynamic"  # 3x8, no 'down', horizon 30


class FakeRecord:
    def __init__(self, i, n_instances):
        self.classifier_error = 0.5 / (i + 1)
        self.error_with_loss = 0.6 / (i + 1)
        self.error_without_loss = 0.4 / (i + 1)
        self.refined = False
        self.updated = True
        self.n_instances = n_instances
        self.seconds = 0.001


class FakeLearner:
    """Remembers the demonstrated command of every world it was shown (later ones win)."""

    def __init__(self, n_steps=1):
        self.n_steps = n_steps
        self.table: dict = {}
        self.iterations = 0
        self.instances = 0

    def partial_fit(self, demos, n_iter=1, callback=None):
        for demo in demos:
            worlds = demo.worlds()
            for t in range(demo.instances_from, len(demo.commands)):
                self.table[worlds[t].key()] = demo.commands[t]
                self.instances += 1
        for _ in range(n_iter):
            if callback is not None:
                callback(FakeRecord(self.iterations, self.instances))
            self.iterations += 1
        return self

    def act(self, world):
        command = self.table.get(world.key())
        return command if command in valid_commands(world) else valid_commands(world)[0]

    def save(self, path):
        table = [[key, command] for key, command in self.table.items()]
        Path(path).write_text(json.dumps({"n": self.n_steps, "iterations": self.iterations,
                                          "table": table}))

    @classmethod
    def load(cls, path):
        data = json.loads(Path(path).read_text())
        model = cls(data["n"])
        model.iterations = data["iterations"]
        model.table = {_tuples(key): command for key, command in data["table"]}
        return model


def _tuples(value):
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


class SlowLearner(FakeLearner):
    """Learns a world's command only after 6 more iterations (several batches of 2)."""

    def __init__(self, n_steps=1):
        super().__init__(n_steps)
        self.waiting: list = []

    def partial_fit(self, demos, n_iter=1, callback=None):
        learnt = FakeLearner(self.n_steps).partial_fit(demos, n_iter=0).table
        self.waiting.append((self.iterations + 6, learnt))
        super().partial_fit([], n_iter=n_iter, callback=callback)
        for due, table in self.waiting:
            if due <= self.iterations:
                self.table.update(table)
        self.waiting = [(due, t) for due, t in self.waiting if due > self.iterations]
        return self


class FakeBaseline:
    def fit(self, demos):
        self.n = len(list(demos))
        return self

    def act(self, world):
        return valid_commands(world)[0]

    def save(self, path):
        Path(path).write_text("{}")

    @classmethod
    def load(cls, path):
        return cls()


def fake_trainer(models_dir, steps=(1, 5), batch=2, learner=FakeLearner, correction_iter=20):
    # corrections are kept: the roll-back drives the real learner (tests/test_app_rollback.py)
    return Trainer(
        models_dir,
        TrainSettings(steps=steps, initial_iter=4, iter_per_demo=2, batch=batch,
                      correction_iter=correction_iter, correction_rollback=False),
        make_learner=lambda n, settings: learner(n),
        load_learner=FakeLearner.load,
        make_baseline=FakeBaseline,
    )


@pytest.fixture
def state(tmp_path):
    return AppState(tmp_path / "data")


@pytest.fixture(params=[FakeLearner, SlowLearner], ids=["fast", "slow"])
def trained(tmp_path, request):
    """An AppState with a running fake trainer and two expert demonstrations."""
    trainer = fake_trainer(tmp_path / "data" / "models", learner=request.param)
    state = AppState(tmp_path / "data", trainer=trainer)
    scenario = state.scenario(SCENARIO)
    for seed in range(2):
        state.save(Demonstrator().demonstrate(scenario, seed=seed))
    trainer.start()
    wait_for(trainer.idle)
    yield state
    trainer.stop()


def expert_commands(state, start=None):
    scenario = state.scenario(SCENARIO)
    return Demonstrator().demonstrate(scenario, start=start or scenario.starts[0]).commands


def expert_app_state(tmp_path):
    """An app state over the fake trainer with two expert demonstrations of :data:`SCENARIO`
    saved and trained on (a generator for a fixture: ``yield from expert_app_state(tmp_path)``)."""
    trainer = fake_trainer(tmp_path / "data" / "models")
    state = AppState(tmp_path / "data", trainer=trainer)
    for seed in range(2):
        state.save(Demonstrator().demonstrate(state.scenario(SCENARIO), seed=seed))
    trainer.start()
    wait_for(trainer.idle)
    yield state
    trainer.stop()
