"""``learch-nav serve``: the command line of the app."""

from __future__ import annotations

import subprocess
import sys
import time
import urllib.request

import pytest

from learch.cli import main


def test_unknown_scenario_is_one_line_and_status_2(tmp_path, capsys):
    assert main(["serve", "--port", "0", "--data", str(tmp_path), "--scenario", "nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope" in err[0]


@pytest.mark.slow
def test_serve_prints_the_url_seeds_demonstrations_and_answers(tmp_path):
    process = subprocess.Popen(
        [sys.executable, "-m", "learch", "serve", "--port", "0", "--data", str(tmp_path)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        deadline = time.monotonic() + 60
        lines = []
        while url is None and time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line:
                break
            lines.append(line)
            if line.startswith("learch-nav: open "):
                url = line.split()[2]
        assert url is not None, "".join(lines) + process.stderr.read()
        assert url.startswith("http://localhost:")
        assert any(str(tmp_path) in line for line in lines)  # the data folder is printed
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200
        assert len(list((tmp_path / "demonstrations").glob("complex-expert-*.yaml"))) >= 3
    finally:
        process.terminate()
        process.wait(10)


@pytest.fixture
def console_logging():
    """``configure_logging`` changes the ``app`` logger for the process: restore it after."""
    import logging

    logger = logging.getLogger("app")
    saved = (list(logger.handlers), logger.level, logger.propagate)
    yield
    logger.handlers[:], logger.level, logger.propagate = saved[0], saved[1], saved[2]


def test_serve_logs_to_the_console_one_line_each(console_logging, capsys):
    import logging

    from app.server import configure_logging

    configure_logging()
    logging.getLogger("app.trainer").warning("could not save %s: %s", "m.json", "disk full")
    logging.getLogger("app.server").info("saved %d expert demonstrations", 4)
    logging.getLogger("app.trainer").debug("not shown")
    assert capsys.readouterr().err.splitlines() == [
        "learch-nav: warning: could not save m.json: disk full",
        "learch-nav: saved 4 expert demonstrations",
    ]


def test_a_failing_batch_is_logged_and_shown(tmp_path, caplog):
    """A training failure goes to the log (not print) and to the Train tab's status."""
    import logging

    from app.store import AppState
    from app.trainer import Trainer, TrainSettings
    from learch.expert.demonstrator import Demonstrator

    class Broken:
        def partial_fit(self, demos, n_iter=1, callback=None):
            raise RuntimeError("no instance")

    trainer = Trainer(tmp_path / "models", TrainSettings(steps=(1,), batch=2, initial_iter=2),
                      make_learner=lambda n, settings: Broken())
    state = AppState(tmp_path, trainer=trainer)
    state.save(Demonstrator().demonstrate(state.scenario("simple-dynamic"), seed=0))
    with caplog.at_level(logging.WARNING, logger="app.trainer"):
        trainer.start()
        deadline = time.monotonic() + 60
        while not trainer.idle() and time.monotonic() < deadline:
            time.sleep(0.02)
        trainer.stop()
    (status,) = trainer.status("simple-dynamic")
    assert status.error == "training failed: RuntimeError: no instance"
    assert status.state.value == "failed"
    assert any(r.name == "app.trainer" and "RuntimeError: no instance" in r.getMessage()
               for r in caplog.records)
