"""No page but the app's own drives it, and no thread of the app races viser (learch_app.origins,
learch_app.viser_shims), against the installed viser: a real server, raw websockets."""

from __future__ import annotations

import asyncio
import logging
import threading
import time
import urllib.request

import pytest
import viser
import websockets.exceptions

from raw_clients import SUBPROTOCOL, RawClient, handshake
from waiting import wait_for

from learch_app import viser_shims
from learch_app.origins import OriginPolicy
from learch_app.server import App, AppSettings
from learch_app.trainer import TrainSettings
from learch.core.errors import UserError


# ------------------------------------------------------------------------------ the policy


@pytest.mark.parametrize("origin", [
    None, "http://localhost:8080", "http://127.0.0.1:8080", "http://[::1]:8080",
    "HTTP://LOCALHOST:8080", "https://localhost:8080",
])
def test_the_page_itself_and_programs_may_connect(origin):
    assert OriginPolicy("127.0.0.1").allows(origin, 8080)


@pytest.mark.parametrize("origin", [
    "http://evil.example", "http://evil.example:8080", "null", "", "file://",
    "http://localhost:8081", "http://localhost", "http://127.0.0.2:8080",
    "http://localhost.evil.example:8080", "http://user@localhost:8080",
    "http://localhost:8080/path", "ws://localhost:8080", "http://localhost:99999",
    "http://[::1", "chrome-extension://abc",
])
def test_any_other_page_may_not(origin):
    assert not OriginPolicy("127.0.0.1").allows(origin, 8080)


def test_with_a_host_the_served_host_may_connect_and_no_other():
    policy = OriginPolicy("192.168.1.5")
    assert policy.allows("http://192.168.1.5:8080", 8080)
    assert policy.allows("http://localhost:8080", 8080)
    assert not policy.allows("http://192.168.1.6:8080", 8080)
    wildcard = OriginPolicy("0.0.0.0", names=frozenset({"myhost.lan"}))
    assert wildcard.allows("http://myhost.lan:8080", 8080, host_header="myhost.lan:8080")
    assert not wildcard.allows("http://evil.example:8080", 8080, host_header="myhost.lan:8080")
    assert not wildcard.allows("http://evil.example:8080", 8080, host_header=None)
    # a name the machine does not go by is refused even as its own page's origin
    assert not OriginPolicy("0.0.0.0").allows("http://myhost.lan:8080", 8080,
                                              host_header="myhost.lan:8080")


# ------------------------------------------------------------------------------ the server


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    settings = AppSettings(data_dir=tmp_path_factory.mktemp("data"), port=0,
                           scenario="simple-dynamic", expert_demos=0,
                           train=TrainSettings(initial_iter=2, iter_per_demo=2, batch=2))
    app = App(settings).start()
    yield app
    app.stop()


@pytest.mark.parametrize("origin", ["http://evil.example", "null", "http://evil.example:{port}",
                                    "http://localhost:{other}", "https://127.0.0.2:{port}"])
def test_a_foreign_origin_is_refused_403(app, origin, caplog):
    origin = origin.format(port=app.port, other=app.port + 1)
    with caplog.at_level(logging.WARNING, logger="learch_app.viser_shims"):
        with pytest.raises(websockets.exceptions.InvalidStatus) as refused:
            handshake(app.port, origin)
    assert refused.value.response.status_code == 403
    assert any("refused a websocket" in r.getMessage() for r in caplog.records)


@pytest.mark.parametrize("origin", ["http://localhost:{port}", "http://127.0.0.1:{port}",
                                    "http://[::1]:{port}", None])
def test_the_page_s_own_origin_connects(app, origin):
    origin = None if origin is None else origin.format(port=app.port)
    with handshake(app.port, origin) as websocket:
        assert websocket.subprotocol == SUBPROTOCOL


def test_the_page_is_still_served(app):
    with urllib.request.urlopen(f"http://127.0.0.1:{app.port}", timeout=10) as response:
        assert response.status == 200 and b"<html" in response.read().lower()


def test_the_shims_were_checked_with_this_viser():
    """Fails when viser changes: read app/viser_shims.py again against the new viser, then
    update VISER_CHECKED."""
    assert viser.__version__ == viser_shims.VISER_CHECKED


def test_a_viser_that_serves_otherwise_does_not_start(monkeypatch):
    import contextlib

    monkeypatch.setattr(viser_shims, "_wrapped_serve",
                        lambda access, engaged, create: contextlib.nullcontext())
    with pytest.raises(UserError, match="cannot install the app's request gate"):
        viser_shims.guarded_server("127.0.0.1", 0)


# ------------------------------------------------------------------------------ threads


def _set_debug(loop: asyncio.AbstractEventLoop, on: bool) -> None:
    """asyncio's debug mode: a loop operation from another thread raises at once, so a
    wake-up of viser's sender from the wrong thread fails every time, not once in 1,000."""
    done = threading.Event()
    loop.call_soon_threadsafe(lambda: (loop.set_debug(on), done.set()))
    done.wait(10)


def test_gui_updates_from_many_threads_race_nothing(app, caplog):
    """The input thread, the ticker and the trainer's redraws change one client's handles
    at once: no exception, and the client's sender never stalls."""
    before = set(app.views)
    errors: list[BaseException] = []
    with RawClient(app.port) as client, caplog.at_level(logging.ERROR):
        (client_id,) = wait_for(lambda: tuple(set(app.views) - before)[:1], 30, "the client")
        view = app.views[client_id]
        _set_debug(app.server.get_event_loop(), True)

        def work(k: int) -> None:
            redraw = (lambda i: view.page.notify("note", f"{k}-{i}"),
                      lambda i: view.demonstrate.draw(), lambda i: view.train.draw())[k % 3]
            for i in range(25):
                try:
                    redraw(i)
                except BaseException as error:  # the assertion below reports it
                    errors.append(error)
                time.sleep(0.03)  # the sender goes idle between updates

        try:
            threads = [threading.Thread(target=work, args=(k,)) for k in range(6)]
            for thread in threads:
                thread.start()
            for thread in threads:
                thread.join()
            time.sleep(0.2)  # idle: the next update must wake the sender
            try:
                view.page.notify("last", "the-last-notification")
            except BaseException as error:
                errors.append(error)
            arrived = wait_for(lambda: b"the-last-notification" in client.received, 10,
                               "the last notification to reach the client")
        finally:
            _set_debug(app.server.get_event_loop(), False)
    assert errors == [] and arrived
    assert [r.getMessage() for r in caplog.records if r.name.startswith(("learch_app", "learch"))] \
        == []


def test_set_from_another_thread_runs_on_the_loop():
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    try:
        buffer = type("Buffer", (), {})()
        buffer.event_loop, buffer.message_event = loop, asyncio.Event()
        assert viser_shims.wake_on_loop(buffer) and viser_shims.wake_on_loop(buffer)
        woken = asyncio.run_coroutine_threadsafe(buffer.message_event.wait(), loop)
        wait_for(lambda: buffer.message_event._waiters, 10, "the coroutine to wait on the event")
        loop.set_debug(True)  # a non-thread-safe wake-up from here would raise
        buffer.message_event.set()
        assert woken.result(10) is True
    finally:
        loop.call_soon_threadsafe(loop.stop)
        thread.join(10)
        loop.close()
