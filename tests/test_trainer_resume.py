"""A kill -9 during the first training loses nothing of it (issue 17, item 5): the trainer's
state file records the budget still to run, and a restart finishes it.

A real process opens the data folder as the app does (``AppState.resume``, the trainer
started) and is killed with SIGKILL after its trainer wrote a batch's model and state file,
the rest of its first budget not yet run. This process then opens the same folder, as a
restarted server would, and trains on to the whole first budget."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

from waiting import wait_for
from learch_app.slots import TrainSettings, read_state
from learch_app.store import AppState
from learch_app.trainer import Trainer
from learch.core.scenario import load_scenario
from learch.demos.files import save_demonstration
from learch.expert.demonstrator import Demonstrator

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = "simple-dynamic"
SETTINGS = dict(steps=(1,), initial_iter=8, iter_per_demo=2, batch=2)
KILLED_AFTER = 4
"""Iterations the killed process has saved (of ``initial_iter``)."""

CHILD = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from learch_app.slots import TrainSettings
    from learch_app.store import AppState
    from learch_app.trainer import Trainer

    data, marker, after = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])
    original = Trainer._save_state

    def save_then_wait(self, slot):
        # the batch's model and state file are written; the parent kills this process here
        original(self, slot)
        if slot.iterations >= after:
            marker.write_text(str(slot.iterations))
            time.sleep(600)

    Trainer._save_state = save_then_wait
    state = AppState(data, trainer=Trainer(data / "models", TrainSettings(**SETTINGS)))
    state.resume()
    state.trainer.start()
    time.sleep(600)
""").replace("SETTINGS", repr(SETTINGS))


def test_a_kill_during_the_first_training_is_finished_after_a_restart(tmp_path):
    data = tmp_path / "data"
    scenario = load_scenario(SCENARIO)
    for seed in range(2):
        save_demonstration(Demonstrator().demonstrate(scenario, seed=seed),
                           data / "demonstrations")
    marker = tmp_path / "killed-at"
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(data), str(marker),
                              str(KILLED_AFTER)], cwd=ROOT,
                             env=dict(os.environ, PYTHONPATH=str(ROOT)),
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        wait_for(lambda: marker.exists() or child.poll() is not None, 300, "the first batches")
        assert child.poll() is None, child.stderr.read().decode()[-2000:]
        os.kill(child.pid, signal.SIGKILL)
        assert child.wait(30) == -signal.SIGKILL
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    state_file = data / "models" / SCENARIO / "learch-n1.state.json"
    seen, history, budget = read_state(state_file.read_text())
    assert len(history) == KILLED_AFTER and len(seen) == 2
    assert budget == SETTINGS["initial_iter"] - KILLED_AFTER  # what the kill cut short

    # the restart: the app opens the same folder
    state = AppState(data, trainer=Trainer(data / "models", TrainSettings(**SETTINGS)))
    state.resume()
    ((status,),) = [state.trainer.status(SCENARIO)]
    assert status.iterations == KILLED_AFTER and status.budget == budget
    state.trainer.start()
    try:
        wait_for(state.trainer.idle, 300, "the restarted trainer")
    finally:
        state.trainer.stop()
    (status,) = state.trainer.status(SCENARIO)
    assert status.iterations == SETTINGS["initial_iter"] and status.demonstrations == 2
    saved = json.loads(state_file.read_text())
    assert len(saved["history"]) == SETTINGS["initial_iter"] and saved["budget"] == 0


def test_a_state_file_without_a_budget_still_loads(tmp_path):
    # files written before the budget was recorded: nothing left to run
    assert read_state(json.dumps({"seen": ["a.yaml"], "history": []})) == (["a.yaml"], [], 0)


def test_a_bad_budget_is_refused():
    for bad in (-1, 1.5, True, "10", 10**7):
        try:
            read_state(json.dumps({"seen": [], "history": [], "budget": bad}))
        except ValueError as error:
            assert str(error).startswith("budget: ")
        else:
            raise AssertionError(f"budget {bad!r} accepted")
