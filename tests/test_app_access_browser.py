"""The launch's token, the Host allow-list and the upload limit in headless Chromium (issue:
Jupyter-grade serving). The server runs in-process on 127.0.0.1 with a token, as
``serve --token`` starts it; the rebinding page is played by a Chromium whose every name
resolves to 127.0.0.1, so nothing leaves the machine."""

from __future__ import annotations

import re

import pytest

from app_browser_setup import context  # noqa: F401 (a fixture)
from raw_clients import raw_request
from waiting import wait_for

from learch_app.access import COOKIE
from learch_app.screenshots import CHROMIUM, LAUNCH_ARGS, activity_button, button, open_page
from learch_app.server import App, AppSettings, launch_settings
from learch_app.store import MAX_UPLOAD_BYTES
from learch_app.trainer import TrainSettings

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def app(browser, tmp_path_factory):
    data = tmp_path_factory.mktemp("data")
    launch = launch_settings("127.0.0.1", 0, data, "simple-dynamic", "paper", True, ())
    settings = AppSettings(data_dir=data, port=0, scenario="simple-dynamic", expert_demos=0,
                           token=launch.token, train=TrainSettings(initial_iter=2, batch=2))
    app = App(settings).start()
    yield app
    app.stop()


def new_client(app, action):
    """Run ``action`` and wait for the page it opens to connect: its view."""
    before = set(app.views)
    action()
    (client_id,) = wait_for(lambda: tuple(set(app.views) - before)[:1], 30,
                            "the page to connect")
    return app.views[client_id]


def test_without_the_token_the_page_is_refused_and_with_it_accepted(app, context, browser):
    plain = f"http://localhost:{app.port}/"
    refused = context.new_page()
    response = refused.goto(plain)
    assert response.status == 403 and "?token=" in refused.content()
    views = set(app.views)

    page, view = open_page(context, app)  # the printed address, with the token
    assert app.settings.token in app.url and app.settings.token not in page.url
    (cookie,) = [c for c in context.cookies() if c["name"] == COOKIE.format(port=app.port)]
    assert cookie["httpOnly"] and cookie["value"] == app.settings.token
    assert view.client.client_id not in views

    # the cookie lets a reload, and a new tab on the plain address, in without the token
    new_client(app, page.reload)
    other = context.new_page()
    new_client(app, lambda: other.goto(plain))
    activity_button(other, "Demonstrate").wait_for()
    # another browser profile, without the cookie, is refused again
    stranger = browser.new_context()
    try:
        assert stranger.new_page().goto(plain).status == 403
    finally:
        stranger.close()


def test_a_rebinding_page_is_refused(app, browser):
    """A page of evil.example whose name now resolves to 127.0.0.1: the browser sends
    ``Host: evil.example:<port>``; refused even with the token."""
    token = app.settings.token
    host = f"evil.example:{app.port}"
    assert raw_request(app.port, (("Host", host),), f"/?token={token}")[0] == 403
    status = raw_request(app.port, (("Host", host), ("Origin", f"http://{host}")),
                         f"/?token={token}", websocket=True)[0]
    assert status == 403
    rebound = browser.browser_type.launch(
        executable_path=CHROMIUM, headless=True,
        args=[*LAUNCH_ARGS, "--host-resolver-rules=MAP * 127.0.0.1"])
    try:
        page = rebound.new_page()
        response = page.goto(f"http://{host}/?token={token}")
        assert response.status == 403 and "--allow-host" in page.content()
        assert page.goto(f"http://127.0.0.1:{app.port}/?token={token}").status == 200
    finally:
        rebound.close()


def test_an_upload_over_the_limit_is_refused_on_the_page(app, context, tmp_path):
    """A 30 MB file is refused when the page announces it; none of it is kept."""
    page, view = open_page(context, app)
    count = len(app.state.entries())
    size = 30 * 1024 * 1024
    huge = tmp_path / "huge.yaml"
    huge.write_bytes(b"#" * size)
    with page.expect_file_chooser() as chooser:
        button(page, "Upload demonstration").click()
    chooser.value.set_files(str(huge))
    expected = f"huge.yaml: file too large ({size} bytes, at most {MAX_UPLOAD_BYTES})"
    page.get_by_text(expected).wait_for(timeout=20_000)
    page.get_by_text("File uploaded successfully").wait_for(state="detached", timeout=2_500)
    assert view.client.gui._current_file_upload_states == {}
    assert len(app.state.entries()) == count
    button(page, "Upload demonstration").wait_for()
    assert button(page, "Upload demonstration").is_enabled()


def test_an_upload_naming_a_server_file_is_refused_revealing_nothing(app, context, tmp_path):
    """A demonstration naming a file on the server (with a value PyYAML's reading refuses, the
    differential of issue 17's item 1) and one naming a missing file, uploaded through the
    page: both refused with the same words, neither quoting the file, nothing saved."""
    from test_upload_gate import NEUTRAL, naming

    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET first line\n")
    page, view = open_page(context, app)
    count = len(app.state.entries())
    answers = []
    for name, target in (("names-a-file.yaml", secret), ("names-nothing.yaml",
                                                          tmp_path / "missing.yaml")):
        upload = tmp_path / name
        upload.write_bytes(naming(app.state, target, "scenario_hash"))
        with page.expect_file_chooser() as chooser:
            button(page, "Upload demonstration").click()
        chooser.value.set_files(str(upload))
        shown = page.get_by_text(f"{name}: scenario_path: refused")
        shown.first.wait_for(timeout=20_000)
        text = shown.first.inner_text()
        assert re.search(NEUTRAL, text) and "TOP-SECRET" not in text
        answers.append(text.replace(name, "FILE"))
    assert answers[0] == answers[1]  # a file and no file read the same
    assert "TOP-SECRET" not in page.content()
    assert len(app.state.entries()) == count
