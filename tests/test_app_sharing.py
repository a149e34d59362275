"""Model snapshots shared by every tab (learch_app.sharing) and the trainer's threads
(learch_app.trainer): several threads act on one snapshot at once and get the commands of a
single-threaded run; the act of a shared model runs alone; the correction goal is checked
without the trainer's lock."""

from __future__ import annotations

import copy
import json
import threading
from pathlib import Path

import pytest
from waiting import wait_for

from learch.core.world import initial_world, valid_commands
from learch.expert.demonstrator import Demonstrator
from learch.learn import Learch
from learch.teach.corrections import Goal
from learch_app.sharing import is_shared, shared
from learch_app.store import AppState
from learch_app.trainer import Trainer, TrainSettings

SCENARIO = "simple-dynamic"
THREADS = 8


@pytest.fixture(scope="module")
def saved_model(tmp_path_factory):
    """A small LEARCH model saved to a file, and the worlds of four expert episodes."""
    state = AppState(tmp_path_factory.mktemp("data"))
    scenario = state.scenario(SCENARIO)
    demos = [Demonstrator().demonstrate(scenario, seed=seed) for seed in range(4)]
    path = tmp_path_factory.mktemp("model") / "learch-n2.json"
    Learch(n_steps=2, n_iter=3).fit(demos[:2]).save(path)
    worlds = [w for demo in demos for w in demo.worlds() if not w.over]
    return path, worlds


def _commands(model, worlds) -> list[tuple[str, tuple[str, ...]]]:
    return [(model.act(w), tuple(model.plan(w, safety="shield").commands)) for w in worlds]


def test_threads_acting_on_one_snapshot_get_the_single_threaded_commands(saved_model):
    path, worlds = saved_model
    expected = _commands(Learch.load(path), worlds)  # a model of its own, one thread
    snapshot = shared(Learch.load(path))  # fresh caches, filled by all the threads at once
    assert isinstance(snapshot, Learch) and is_shared(snapshot)
    start = threading.Barrier(THREADS)
    results: dict[int, list] = {}

    def run(k: int) -> None:
        order = worlds[k:] + worlds[:k]  # each thread misses the caches in another order
        start.wait(timeout=30)
        got = _commands(snapshot, order)
        results[k] = got[len(worlds) - k:] + got[:len(worlds) - k]

    threads = [threading.Thread(target=run, args=(k,)) for k in range(THREADS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    assert sorted(results) == list(range(THREADS))
    for k in range(THREADS):
        assert results[k] == expected, f"thread {k}"


class Meeting:
    """A model whose ``act`` waits for a second caller to be inside ``act`` too."""

    def __init__(self):
        self.barrier = threading.Barrier(2)
        self.met: list[bool] = []

    def act(self, world):
        try:
            self.barrier.wait(timeout=0.5)
            self.met.append(True)
        except threading.BrokenBarrierError:
            self.met.append(False)
        return "stop"


def _two_at_once(model) -> list[bool]:
    threads = [threading.Thread(target=model.act, args=(None,)) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30)
    return model.met


def test_a_shared_model_acts_for_one_thread_at_a_time():
    assert _two_at_once(Meeting()) == [True, True]  # unshared: two threads inside act at once
    model = shared(Meeting())
    assert _two_at_once(model) == [False, False]  # shared: the second waits for the first
    assert type(model).__name__ == "Meeting" and isinstance(model, Meeting)


def test_a_copy_of_a_shared_model_is_a_plain_model(saved_model):
    path, worlds = saved_model
    snapshot = shared(Learch.load(path))
    twin = copy.deepcopy(snapshot)
    assert type(twin) is Learch and not is_shared(twin)
    assert twin.act(worlds[0]) == snapshot.act(worlds[0])
    assert shared(snapshot) is snapshot and shared(None) is None


class ProbingLearner:
    """Learns the demonstrated commands; when the trainer thread acts with it (the goal
    check of a correction), it asks another thread to read the trainer's status meanwhile."""

    trainer: Trainer | None = None
    probes: list[bool] = []

    def __init__(self, n_steps=1):
        self.n_steps, self.table, self.iterations = n_steps, {}, 0

    def partial_fit(self, demos, n_iter=1, callback=None):
        for demo in demos:
            for world, command in zip(demo.worlds(), demo.commands):
                self.table[str(world.key())] = command
        self.iterations += n_iter
        return self

    def act(self, world):
        if threading.current_thread().name == "learch-trainer":
            reader = threading.Thread(target=self.trainer.status, args=(SCENARIO,))
            reader.start()
            reader.join(timeout=10)
            self.probes.append(not reader.is_alive())
        command = self.table.get(str(world.key()))
        return command if command in valid_commands(world) else valid_commands(world)[0]

    def save(self, path):
        Path(path).write_text(json.dumps({"n": self.n_steps, "table": self.table}))

    @classmethod
    def load(cls, path):
        data = json.loads(Path(path).read_text())
        model = cls(data["n"])
        model.table = data["table"]
        return model


class Baseline:
    def fit(self, demos):
        return self

    def save(self, path):
        Path(path).write_text("{}")


def test_the_correction_goal_is_checked_without_the_trainer_lock(tmp_path):
    trainer = Trainer(tmp_path / "data" / "models",
                      TrainSettings(steps=(1,), initial_iter=2, iter_per_demo=2, batch=2),
                      make_learner=lambda n, settings: ProbingLearner(n),
                      load_learner=ProbingLearner.load, make_baseline=Baseline)
    ProbingLearner.trainer, ProbingLearner.probes = trainer, []
    state = AppState(tmp_path / "data", trainer=trainer)
    scenario = state.scenario(SCENARIO)
    state.save(Demonstrator().demonstrate(scenario, seed=0))
    trainer.start()
    try:
        wait_for(trainer.idle, 30, "the first training")
        world = initial_world(scenario)
        state.save(Demonstrator().demonstrate(scenario, seed=1),
                   goal=Goal(1, world, valid_commands(world)[0]))
        wait_for(lambda: ProbingLearner.probes and trainer.idle(), 30, "the goal's check")
    finally:
        trainer.stop()
    # the status was read while the trainer thread checked the goal (it held no lock)
    assert ProbingLearner.probes and all(ProbingLearner.probes)
