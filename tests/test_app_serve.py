"""``learch-nav serve``: the command line of the app."""

from __future__ import annotations

import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest

from learch.cli import main
from waiting import served_url, wait_for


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
        url, lines = served_url(process)
        assert url.startswith("http://localhost:")
        assert any(str(tmp_path) in line for line in lines)  # the data folder is printed
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200
        assert len(list((tmp_path / "demonstrations").glob("complex-expert-*.yaml"))) >= 3
    finally:
        process.terminate()
        process.wait(10)


def test_serve_logs_to_the_console_one_line_each(capsys):
    import logging

    from learch_app.server import configure_logging

    configure_logging()
    logging.getLogger("learch_app.trainer").warning("could not save %s: %s", "m.json", "disk full")
    logging.getLogger("learch_app.server").info("saved %d expert demonstrations", 4)
    logging.getLogger("learch_app.trainer").debug("not shown")
    assert capsys.readouterr().err.splitlines() == [
        "learch-nav: warning: could not save m.json: disk full",
        "learch-nav: saved 4 expert demonstrations",
    ]


def test_a_failing_batch_is_logged_and_shown(tmp_path, caplog):
    """A training failure goes to the log (not print) and to the Train tab's status."""
    import logging

    from learch_app.store import AppState
    from learch_app.trainer import Trainer, TrainSettings
    from learch.expert.demonstrator import Demonstrator

    class Broken:
        def partial_fit(self, demos, n_iter=1, callback=None):
            raise RuntimeError("no instance")

    trainer = Trainer(tmp_path / "models", TrainSettings(steps=(1,), batch=2, initial_iter=2),
                      make_learner=lambda n, settings: Broken())
    state = AppState(tmp_path, trainer=trainer)
    state.save(Demonstrator().demonstrate(state.scenario("simple-dynamic"), seed=0))
    with caplog.at_level(logging.WARNING, logger="learch_app.trainer"):
        trainer.start()
        wait_for(trainer.idle, 60, "the trainer to fail and stop")
        trainer.stop()
    (status,) = trainer.status("simple-dynamic")
    assert status.error == "training failed: RuntimeError: no instance"
    assert status.state.value == "failed"
    assert any(r.name == "learch_app.trainer" and "RuntimeError: no instance" in r.getMessage()
               for r in caplog.records)


# ------------------------------------------------------------------------------ start-up


def _unusable_folders(tmp_path):
    a_file = tmp_path / "a-file"
    a_file.write_text("not a folder")
    cases = {"a file": a_file, "below a file": a_file / "data"}
    if Path("/sys").is_dir():  # read-only even for root
        cases["not writable"] = Path("/sys/learch-nav-test/data")
    return cases


def test_an_unusable_data_folder_is_one_line_and_status_2(tmp_path, capsys):
    for what, folder in _unusable_folders(tmp_path).items():
        assert main(["serve", "--port", "0", "--data", str(folder)]) == 2, what
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("learch-nav: error: data folder "), what
        assert str(folder) in err[0] and "Traceback" not in err[0], what


def test_start_removes_only_the_temporary_files_of_interrupted_writes(tmp_path):
    from learch_app.server import App, AppSettings

    data, outside = tmp_path / "data", tmp_path / "outside"
    models = data / "models" / "complex"
    models.mkdir(parents=True)
    (data / "demonstrations").mkdir()
    outside.mkdir()
    left = [data / "demonstrations" / ".complex-human-x.yaml.k3_a9z0q.tmp",
            models / ".learch-n1.json.abcdefgh.tmp", models / ".learch-n1.state.json.0123_567.tmp"]
    kept = [data / "demonstrations" / "notes.tmp", data / "demonstrations" / "x.yaml.tmp",
            data / "demonstrations" / ".x.yaml.short.tmp", models / ".hidden",
            outside / ".learch-n1.json.abcdefgh.tmp"]
    for path in left + kept:
        path.write_text("half-written")
    (data / "models" / "elsewhere").symlink_to(outside)
    App(AppSettings(data_dir=data, port=0, expert_demos=0))
    assert [p for p in left if p.exists()] == []
    assert [p for p in kept if not p.exists()] == []


# ------------------------------------------------------------------------------ the page


class Notice:
    """A shown notification of :class:`FakeClient`."""

    def __init__(self, client, note):
        self.client, self.note = client, note

    def remove(self):
        self.client.removed.append(self.note)


class FakeClient:
    """What :class:`learch_app.tabs.base.Page` uses of a viser client, recorded."""

    client_id = 7

    def __init__(self):
        self.notes: list[tuple[str, str, str]] = []
        self.removed: list[tuple[str, str, str]] = []

    def add_notification(self, title, body, color=None, auto_close_seconds=None):
        self.notes.append((title, body, color))
        return Notice(self, (title, body, color))

    def atomic(self):
        import contextlib

        return contextlib.nullcontext()


@pytest.fixture
def page(tmp_path):
    from learch_app.session import Session
    from learch_app.store import AppState
    from learch_app.tabs.base import Page

    page = Page(FakeClient(), Session(AppState(tmp_path / "data"), "simple-dynamic"))
    yield page
    page.close()


def test_an_unexpected_failure_reaches_the_page_and_the_log(page, caplog):
    import logging

    def broken():
        raise RecursionError("maximum recursion depth exceeded")

    with caplog.at_level(logging.ERROR, logger="learch_app.tabs.base"):
        assert page.attempt(broken) is None
        assert page.attempt(broken, title="Upload refused") is None
    (first, _, colour), (second, body, _) = page.client.notes
    assert (first, second, colour) == ("Failed", "Upload refused", "red")
    assert "RecursionError" in body and "log" in body
    records = [r for r in caplog.records if r.exc_info and r.exc_info[0] is RecursionError]
    assert len(records) == 2 and "broken" in records[0].getMessage()


def test_an_upload_failing_unexpectedly_is_refused_on_the_page(page, monkeypatch):
    from learch.demos import files as demos_io

    def crash(*args, **kwargs):
        raise OverflowError("date value out of range")

    monkeypatch.setattr(demos_io, "read_document", crash)
    assert page.attempt(page.state.upload, "x.yaml", b"a: 1\n", title="Upload refused") is None
    ((title, body, colour),) = page.client.notes
    assert (title, colour) == ("Upload refused", "red") and "OverflowError" in body
    assert page.state.entries() == []


def test_a_failing_input_handler_is_shown_too(page, caplog):
    import logging

    done = []

    def handler(event):
        done.append(event)
        raise KeyError("gone")

    import asyncio

    with caplog.at_level(logging.ERROR, logger="learch_app.tabs.base"):
        asyncio.run(page.ordered(handler)("click"))
        page.close()
        page._worker.join(10)
    assert done == ["click"]
    assert [(t, c) for t, _, c in page.client.notes] == [("Failed", "red")]
    assert any(r.exc_info and r.exc_info[0] is KeyError for r in caplog.records)


def test_a_huge_message_is_cut_on_the_page(page):
    page.notify("Refused", "x" * 100_000)
    ((_, body, _),) = page.client.notes
    assert len(body) <= 400 and body.endswith("…")


def test_the_same_notification_again_replaces_the_earlier_one(page):
    """Four refused keys on Compare made a stack of four identical notices."""
    for _ in range(4):
        page.notify("Refused", "the keys drive the robot in Demonstrate", color="red")
    page.notify("Refused", "something else", color="red")
    assert len(page.client.notes) == 5
    assert page.client.removed == [("Refused", "the keys drive the robot in Demonstrate",
                                    "red")] * 3  # one left on the page, and the other one
