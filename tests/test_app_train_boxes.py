"""The Train tab's N boxes under quick clicks (issue 18, found in CI), without a browser: a real
server and a viser client (tests/raw_clients.py) sending the page's messages, the order of the
race forced with a gate in the session's ``set_training_steps``.

The race: the page's redraw for a first click set every box from the server's steps, and so
reset a box whose second click had already arrived (its handler still queued); the reset, a
server-side write, also ran the box's own handler as if the person had clicked (an echo)."""

from __future__ import annotations

import asyncio
import threading

import pytest
from viser._messages import GuiUpdateMessage

from raw_clients import RawClient, encode
from waiting import wait_for

from learch_app import text
from learch_app.server import App, AppSettings
from learch_app.trainer import TrainSettings

SCENARIO = "simple-dynamic"


@pytest.fixture
def page(tmp_path):
    """``(app, client, view)``: a page without a browser; N=1, 2, 3 trained (no
    demonstrations, so nothing trains meanwhile)."""
    app = App(AppSettings(data_dir=tmp_path / "data", port=0, scenario=SCENARIO, expert_demos=0,
                          train=TrainSettings(steps=(1, 2, 3), initial_iter=2, batch=2))).start()
    try:
        with RawClient(app.port) as client:
            (client_id,) = wait_for(lambda: tuple(app.views)[:1], 30, "the client")
            yield app, client, app.views[client_id]
    finally:
        app.stop()


def click(client, box, value: bool) -> None:
    """What the page sends when the person sets ``box`` to ``value``."""
    client.send(encode(GuiUpdateMessage(box._impl.uuid, {"value": value})))


def settled(view) -> None:
    """Wait until the page's input thread has run every event queued so far, those the
    server's own writes scheduled on viser's event loop included."""
    done = threading.Event()
    loop = view.train.gui_steps[0]._impl.gui_api._event_loop
    asyncio.run_coroutine_threadsafe(view.page.ordered(lambda _: done.set())(None), loop)
    wait_for(done.is_set, 30, "the queued events")


def gate(view, monkeypatch, method: str = "set_training_steps"):
    """The session's ``method`` held at its first call until the gate opens;
    ``(entered, open, calls)``."""
    entered, opened, calls = threading.Event(), threading.Event(), []
    original = getattr(view.session, method)

    def held(steps):
        calls.append(steps if isinstance(steps, bool) else tuple(steps))
        if len(calls) == 1:
            entered.set()
            assert opened.wait(30)
        original(steps)

    monkeypatch.setattr(view.session, method, held)
    return entered, opened, calls


def test_a_redraw_for_one_click_does_not_undo_a_click_made_meanwhile(page, monkeypatch):
    app, client, view = page
    train, trainer = view.train, app.trainer
    two, three = train.gui_steps[1], train.gui_steps[2]
    entered, opened, _ = gate(view, monkeypatch)
    click(client, two, False)
    assert entered.wait(30)  # the first click's handler runs, its redraw not yet
    click(client, three, False)
    wait_for(lambda: three.value is False, 30, "the second click at the server")
    opened.set()  # now the first click's redraw runs, the second click queued behind it
    settled(view)  # both clicks' handlers have run
    assert trainer.steps() == (1,)
    assert [box.value for box in train.gui_steps] == [True, False, False, False, False]


def test_a_box_set_by_the_server_is_not_taken_for_a_click(page, monkeypatch):
    app, client, view = page
    train = view.train
    _, opened, calls = gate(view, monkeypatch)
    opened.set()
    app.trainer.set_steps((1,))  # as from another tab: this page's redraw follows
    train.draw()
    assert [box.value for box in train.gui_steps] == [True, False, False, False, False]
    settled(view)
    assert calls == []  # the boxes the redraw set did not act as clicks
    assert app.trainer.steps() == (1,)


def test_unticking_the_last_n_is_refused_with_a_message(page, monkeypatch):
    app, client, view = page
    train = view.train
    notes = []
    monkeypatch.setattr(view.page, "notify", lambda *args, **kwargs: notes.append(args))
    for box in train.gui_steps[1:3]:
        click(client, box, False)
    wait_for(lambda: app.trainer.steps() == (1,), 30, "N=2 and N=3 unticked")
    click(client, train.gui_steps[0], False)
    wait_for(lambda: notes, 30, "the refusal")
    settled(view)
    assert notes == [("Refused", text.LAST_STEP_REFUSED)]
    assert app.trainer.steps() == (1,)
    assert train.gui_steps[0].value is True  # the box back on


def test_pause_clicked_twice_quickly_ends_as_the_second_click(page, monkeypatch):
    app, client, view = page
    pause = view.train.gui_pause
    entered, opened, calls = gate(view, monkeypatch, "pause_training")
    click(client, pause, True)
    assert entered.wait(30)
    click(client, pause, False)
    wait_for(lambda: pause.value is False, 30, "the second click at the server")
    opened.set()
    settled(view)
    assert calls == [True, False] and app.trainer.paused() is False
    assert pause.value is False
