"""What the browser tests of the app share: one server per test module (in-process, a free port, a
temporary data folder, small training settings), a browser context per test, a page reloaded
(:func:`reload`), and readers of the data folder."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from waiting import wait_for
from learch_app.screenshots import activity_button
from learch_app.server import App, AppSettings
from learch_app.trainer import TrainSettings
from learch.demos import files as demos_io



ARTIFACTS = Path(__file__).resolve().parents[1] / "test-artifacts"
SCENARIO = "complex"
TRAIN = TrainSettings(steps=(1, 5), initial_iter=4, iter_per_demo=2, batch=2, correction_iter=40,
                      correction_rollback=False)
"""Corrections are kept here: the Correct tests follow a kept correction's page (the roll-back
of one that breaks the training starts, and its page text, is tests/test_app_rollback.py)."""
MODELS_TIMEOUT = 90.0


@pytest.fixture(scope="module")
def app(browser, tmp_path_factory):
    data = tmp_path_factory.mktemp("data")
    app = App(AppSettings(data_dir=data, port=0, scenario=SCENARIO, train=TRAIN,
                          expert_demos=2)).start()
    yield app
    app.stop()


@pytest.fixture
def context(browser):
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    yield context
    context.close()


class SentCommands:
    """How many keyboard commands each page of a browser context has sent the server: viser
    sends one ``CommandTriggerMessage`` frame per hotkey taken, counted here from the page's
    websocket (create before the context's first page).

    So a test can tell a key the page never took (the focus elsewhere: press it again) from one
    the server has not handled yet (loaded machine: wait, never press it twice)."""

    FRAME = b"CommandTriggerMessage"

    def __init__(self, context):
        self._sent: dict[object, int] = {}
        context.on("page", self._watch)

    def _watch(self, page) -> None:
        self._sent[page] = 0

        def frame(payload) -> None:
            if isinstance(payload, bytes) and self.FRAME in payload:
                self._sent[page] += 1

        page.on("websocket", lambda socket: socket.on("framesent", frame))

    def count(self, page) -> int:
        return self._sent[page]

    def wait_sent(self, page, before: int, timeout: float) -> bool:
        """Whether ``page`` sends a command after ``before`` within ``timeout`` seconds (the
        page's own waits, so that playwright delivers the frame events meanwhile)."""
        deadline = time.monotonic() + timeout
        while self._sent[page] <= before:
            if time.monotonic() > deadline:
                return False
            page.wait_for_timeout(20)
        return True


def reload(page, app, timeout: float = 30.0):
    """Reload ``page`` and return the app's view of the page it becomes (a new client), once
    its row of activities is drawn."""
    before = set(app.views)
    page.reload()
    (client_id,) = wait_for(lambda: tuple(set(app.views) - before)[:1], timeout, "the reload")
    view = app.views[client_id]
    activity_button(page, "Demonstrate").wait_for()
    return view


def models_ready(app):
    trainer = app.trainer
    return wait_for(lambda: trainer.snapshot(SCENARIO, 1) is not None
                    and trainer.snapshot(SCENARIO, 5) is not None, MODELS_TIMEOUT,
                    "the first N=1 and N=5 models")


def saved(app, source=None):
    """The demonstration files in the data folder (not the temporary files of a write)."""
    demos = [demos_io.load_demonstration(p)
             for p in demos_io.demonstration_files(app.state.demos_dir)]
    return [d for d in demos if source is None or d.source == source]


def files(app):
    """The names of the demonstration files in the data folder."""
    return [p.name for p in demos_io.demonstration_files(app.state.demos_dir)]


def check_png(path: Path) -> None:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000


