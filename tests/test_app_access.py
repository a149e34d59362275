"""Who may use the app and what it takes from them (learch_app.access, learch_app.origins, learch_app.viser_shims):
the Host allow-list against DNS rebinding, the launch's token and its cookie, repeated
headers, the websocket's message limit and uploads refused at their announced size. The
policy as pure functions, then a real server on 127.0.0.1 driven with raw requests."""

from __future__ import annotations

import http
import logging
import secrets
import urllib.error
import urllib.request
import uuid

import pytest
import websockets.exceptions
from viser._messages import FileTransferPart, FileTransferStartUpload

from raw_clients import RawClient, encode, handshake, raw_request
from waiting import served_url, wait_for

from learch_app.access import COOKIE, MAX_MESSAGE_BYTES, PASS, Access, UploadGate, split_token
from learch_app.origins import OriginPolicy, host_name, is_loopback, machine_names
from learch_app.server import App, AppSettings, launch_settings
from learch_app.store import MAX_UPLOAD_BYTES
from learch_app.trainer import TrainSettings
from learch.cli import main
from learch.core.errors import UserError

PORT = 8094
TOKEN = secrets.token_urlsafe(32)


def page(host: str = f"localhost:{PORT}", *more: tuple[str, str]):
    return (("Host", host), *more)


def socket_(host: str = f"localhost:{PORT}", *more: tuple[str, str]):
    return page(host, ("Upgrade", "websocket"), *more)


# ------------------------------------------------------------------------------ Host names


def test_the_issue_s_rebinding_case_is_refused():
    assert not OriginPolicy("0.0.0.0").allows("http://evil.example:8094", 8094,
                                              "evil.example:8094")


@pytest.mark.parametrize("host", [
    "localhost:8094", "127.0.0.1:8094", "[::1]:8094", "LOCALHOST", "localhost:1",
    "192.168.1.5:8094", "10.0.0.7", "[fe80::1]:8094",  # addresses: rebinding sends a name
])
def test_loopback_names_and_addresses_are_answered(host):
    assert OriginPolicy("127.0.0.1").host_allowed(host)
    assert OriginPolicy("0.0.0.0").host_allowed(host)


@pytest.mark.parametrize("host", [
    "evil.example:8094", "evil.example", "localhost.evil.example:8094", "127.0.0.1.nip.io",
    "user@localhost:8094", "localhost:8094/x", "", None, "localhost.", "myhost.lan",
])
def test_any_other_name_is_not(host):
    assert not OriginPolicy("0.0.0.0").host_allowed(host)
    assert not OriginPolicy("127.0.0.1").host_allowed(host)


def test_the_bound_name_the_machine_s_names_and_allowed_names_are_answered():
    assert OriginPolicy("myhost.lan").host_allowed("myhost.lan:8094")
    assert not OriginPolicy("0.0.0.0").host_allowed("0.0.0.0.evil.example")
    policy = OriginPolicy("0.0.0.0", machine_names() | {host_name("Proxy.Example.")})
    for name in machine_names():
        assert policy.host_allowed(f"{name}:8094")
    assert policy.host_allowed("proxy.example:443")
    assert not policy.host_allowed("other.example")
    # the page's own origin on an allowed name connects; a rebinding page's does not
    assert policy.allows("http://proxy.example:8094", 8094, "proxy.example:8094")
    assert not policy.allows("http://evil.example:8094", 8094, "evil.example:8094")
    assert not policy.allows("http://proxy.example:8094", 8094, "evil.example:8094")


@pytest.mark.parametrize("name", ["a b", "*", "", "evil.example/x", "-x", "x" * 300, "é.fr"])
def test_a_bad_allow_host_is_a_user_error(name):
    with pytest.raises(UserError, match="--allow-host"):
        host_name(name)


def test_loopback_hosts():
    assert all(map(is_loopback, ["127.0.0.1", "127.0.0.2", "localhost", "::1", "[::1]"]))
    assert not any(map(is_loopback, ["0.0.0.0", "::", "192.168.1.5", "myhost.lan"]))


# ------------------------------------------------------------------------------ the verdicts


def test_without_a_token_the_page_and_its_own_websocket_pass():
    access = Access(OriginPolicy("127.0.0.1"))
    assert access.judge("/", page(), PORT) is PASS
    assert access.judge("/", socket_(f"127.0.0.1:{PORT}",
                                     ("Origin", f"http://127.0.0.1:{PORT}")), PORT) is PASS


def test_a_rebinding_host_is_refused_for_the_page_and_the_websocket():
    access = Access(OriginPolicy("0.0.0.0"), TOKEN)
    cookie = ("Cookie", f"{COOKIE.format(port=PORT)}={TOKEN}")
    for headers in (page("evil.example:8094", cookie),
                    socket_("evil.example:8094", cookie, ("Origin", "http://evil.example:8094"))):
        verdict = access.judge(f"/?token={TOKEN}", headers, PORT)
        assert verdict.status == http.HTTPStatus.FORBIDDEN and "evil.example" in verdict.log


@pytest.mark.parametrize("name", ["Origin", "Host", "Authorization", "Upgrade",
                                  "Accept-Encoding"])
def test_a_repeated_header_is_a_clean_400(name):
    access = Access(OriginPolicy("127.0.0.1"))
    headers = socket_(f"localhost:{PORT}", ("Origin", f"http://localhost:{PORT}"))
    value = dict(headers).get(name)
    twice = (name.lower(), value) if value else ((name, "x"), (name.lower(), "x"))
    verdict = access.judge("/", (*headers, *([twice] if value else twice)), PORT)
    assert verdict.status == http.HTTPStatus.BAD_REQUEST and name.lower() in verdict.body
    assert access.judge("/", page("localhost", ("Cookie", "a=1"), ("Cookie", "b=2")),
                        PORT) is PASS  # cookies may come in several headers


def test_no_host_header_is_a_400():
    verdict = Access(OriginPolicy("127.0.0.1")).judge("/", (), PORT)
    assert verdict.status == http.HTTPStatus.BAD_REQUEST


def test_with_a_token_a_request_without_it_is_refused():
    access = Access(OriginPolicy("127.0.0.1"), TOKEN)
    wrong = TOKEN[:-1] + ("A" if TOKEN[-1] != "A" else "B")
    for path, headers in [("/", page()), ("/index.html", page()), (f"/?token={wrong}", page()),
                          ("/", page(f"localhost:{PORT}", ("Authorization", f"token {wrong}"))),
                          ("/", page(f"localhost:{PORT}", ("Cookie", f"{COOKIE.format(port=1)}"
                                                                     f"={TOKEN}"))),
                          ("/", socket_()), ("/?token=é", socket_())]:
        verdict = access.judge(path, headers, PORT)
        assert verdict.status == http.HTTPStatus.FORBIDDEN, (path, headers)
        assert "token" in verdict.body and TOKEN not in verdict.body + verdict.log


def test_the_token_in_the_address_sets_the_cookie_and_leaves_the_address():
    access = Access(OriginPolicy("127.0.0.1"), TOKEN)
    verdict = access.judge(f"/?darkMode&token={TOKEN}&x=1", page(), PORT)
    assert verdict.status == http.HTTPStatus.FOUND
    headers = dict(verdict.headers)
    assert headers["Location"] == "/?darkMode&x=1"
    name, _, rest = headers["Set-Cookie"].partition("=")
    assert name == COOKIE.format(port=PORT) and rest.startswith(f"{TOKEN};")
    assert {"HttpOnly", "SameSite=Lax", "Path=/"} <= {p.strip() for p in rest.split(";")}
    # the cookie lets the next requests in: a reload, the websocket
    cookie = ("Cookie", f"other=1; {COOKIE.format(port=PORT)}={TOKEN}")
    assert access.judge("/", page(f"localhost:{PORT}", cookie), PORT) is PASS
    assert access.judge("/", socket_(f"localhost:{PORT}", cookie,
                                     ("Origin", f"http://localhost:{PORT}")), PORT) is PASS


def test_programs_give_the_token_in_the_address_or_a_header():
    access = Access(OriginPolicy("127.0.0.1"), TOKEN)
    assert access.judge(f"/?token={TOKEN}", socket_(), PORT) is PASS
    assert access.judge("/", socket_(f"localhost:{PORT}",
                                     ("Authorization", f"token {TOKEN}")), PORT) is PASS


def test_the_token_does_not_excuse_a_foreign_origin():
    access = Access(OriginPolicy("127.0.0.1"), TOKEN)
    verdict = access.judge(f"/?token={TOKEN}", socket_(f"localhost:{PORT}",
                                                       ("Origin", "http://evil.example")), PORT)
    assert verdict.status == http.HTTPStatus.FORBIDDEN and "origin" in verdict.log


@pytest.mark.parametrize("path, rest", [
    (f"/?token={TOKEN}", "/"), (f"//evil.example/?token={TOKEN}", "/evil.example/"),
    (f"/a?token={TOKEN}&token=x&b", "/a?b"), ("/a?tokens=1", "/a?tokens=1"),
])
def test_the_redirect_stays_on_the_app(path, rest):
    assert split_token(path)[0] == rest


# ------------------------------------------------------------------------------ uploads


def test_an_upload_over_the_limit_is_refused_at_its_announcement():
    gate = UploadGate(limit=1000)
    assert gate.start("big", 30_000_000, 58) == "file too large (30000000 bytes, at most 1000)"
    assert not gate.part("big", 512)  # its parts are dropped
    assert gate.start("ok", 1000, 2) is None
    assert gate.part("ok", 600) and gate.part("ok", 400)
    assert not gate.part("ok", 1)  # done: nothing more of it


def test_parts_beyond_the_announced_size_are_dropped():
    gate = UploadGate(limit=1000)
    assert gate.start("liar", 10, 1) is None
    assert not gate.part("liar", 900)
    assert not gate.part("liar", 5)


@pytest.mark.parametrize("size, parts", [(-1, 1), (10, 0), (0, 1), (3, 4), (True, 1),
                                         (10.0, 1), ("10", 1), (None, 1)])
def test_an_announcement_viser_s_page_would_not_send_is_refused(size, parts):
    assert UploadGate(limit=1000).start("t", size, parts) is not None


def test_a_few_uploads_at_once_and_no_more():
    gate = UploadGate(limit=1000, at_once=2)
    assert gate.start("a", 10, 1) is None and gate.start("b", 10, 1) is None
    assert gate.start("a", 10, 1) is not None  # the same transfer twice
    assert "at once" in gate.start("c", 10, 1)
    assert gate.part("a", 10) and gate.start("c", 10, 1) is None
    assert gate.start("empty", 0, 0) is None  # an empty file has no parts to wait for


# ------------------------------------------------------------------------------ the server


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    settings = AppSettings(data_dir=tmp_path_factory.mktemp("data"), port=0,
                           scenario="simple-dynamic", expert_demos=0, token=TOKEN,
                           train=TrainSettings(initial_iter=2, iter_per_demo=2, batch=2))
    app = App(settings).start()
    yield app
    app.stop()


def cookie(app) -> tuple[str, str]:
    return ("Cookie", f"{COOKIE.format(port=app.port)}={TOKEN}")


def test_the_page_needs_the_token_then_the_cookie(app):
    here = f"127.0.0.1:{app.port}"
    assert raw_request(app.port, page(here))[0] == 403
    status, headers, _ = raw_request(app.port, page(here), path=f"/?token={TOKEN}")
    assert status == 302 and headers["location"] == ["/"]
    (set_cookie,) = headers["set-cookie"]
    assert set_cookie.startswith(f"{COOKIE.format(port=app.port)}={TOKEN};")
    status, _, body = raw_request(app.port, page(here, cookie(app)))
    assert status == 200 and b"<html" in body.lower()


def test_the_printed_address_opens_the_page_in_a_cookie_keeping_client(app):
    import http.cookiejar

    opener = urllib.request.build_opener(
        urllib.request.HTTPCookieProcessor(http.cookiejar.CookieJar()))
    assert app.url.endswith(f"/?token={TOKEN}")
    with opener.open(app.url.replace("localhost", "127.0.0.1"), timeout=10) as response:
        assert response.status == 200 and response.url.endswith(f":{app.port}/")
    with pytest.raises(urllib.error.HTTPError) as refused:
        urllib.request.urlopen(f"http://127.0.0.1:{app.port}/", timeout=10)
    assert refused.value.code == 403


def test_the_websocket_needs_the_token(app):
    origin = f"http://localhost:{app.port}"
    with pytest.raises(websockets.exceptions.InvalidStatus) as refused:
        handshake(app.port, origin)
    assert refused.value.response.status_code == 403
    for path, headers in [("/", dict([cookie(app)])), (f"/?token={TOKEN}", None),
                          ("/", {"Authorization": f"token {TOKEN}"})]:
        with handshake(app.port, origin, path, headers) as websocket:
            assert websocket.subprotocol.startswith("viser-v")


def test_a_rebinding_host_is_refused_even_with_the_token(app, caplog):
    host = f"evil.example:{app.port}"
    with caplog.at_level(logging.WARNING, logger="learch_app.viser_shims"):
        assert raw_request(app.port, page(host, cookie(app)), f"/?token={TOKEN}")[0] == 403
        status, _, body = raw_request(app.port, page(host, cookie(app),
                                                     ("Origin", f"http://{host}")),
                                      f"/?token={TOKEN}", websocket=True)
    assert status == 403 and b"--allow-host" in body
    assert sum("evil.example" in r.getMessage() for r in caplog.records) == 2


def test_two_origin_headers_are_a_400_not_a_500(app, caplog):
    here = f"127.0.0.1:{app.port}"
    origin = ("Origin", f"http://{here}")
    with caplog.at_level(logging.WARNING):
        for headers in [page(here, cookie(app), origin, origin),
                        page(here, cookie(app), ("Origin", "http://evil.example"), origin),
                        page(here, cookie(app), ("Host", here))]:
            assert raw_request(app.port, headers, websocket=True)[0] == 400
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR]


def _closed_code(app, data) -> int:
    with handshake(app.port, None, f"/?token={TOKEN}") as websocket:
        websocket.send(data)
        with pytest.raises(websockets.exceptions.ConnectionClosed) as closed:
            for _ in range(1000):
                websocket.recv(timeout=10)
    return closed.value.rcvd.code


def test_a_message_over_the_limit_closes_the_websocket(app):
    assert _closed_code(app, b"\0" * (MAX_MESSAGE_BYTES + 1)) == 1009


def test_what_is_not_a_viser_message_closes_it_without_a_traceback(app, caplog):
    with caplog.at_level(logging.WARNING):
        assert _closed_code(app, b"\x93garbage") == 1007
        assert _closed_code(app, encode_type("NoSuchMessage")) == 1007
        assert _closed_code(app, "text") == 1003
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR or r.exc_info]


def encode_type(name: str) -> bytes:
    import msgspec

    return msgspec.msgpack.encode({"type": name})


def _upload(button: str, name: str, size: int, parts: int):
    transfer = str(uuid.uuid4())
    return transfer, encode(FileTransferStartUpload(button, transfer, name, "text/plain",
                                                    parts, size))


def _part(button: str, transfer: str, index: int, content: bytes) -> bytes:
    return encode(FileTransferPart(button, transfer, index, content))


def test_an_upload_over_the_limit_is_refused_before_its_parts(app):
    before = set(app.views)
    with RawClient(app.port, f"/?token={TOKEN}") as client:
        (client_id,) = wait_for(lambda: tuple(set(app.views) - before)[:1], 30, "the client")
        view = app.views[client_id]
        button = view.saved.gui_upload._impl.uuid
        states = view.client.gui._current_file_upload_states
        size = 60 * 512 * 1024
        big, start = _upload(button, "big.yaml", size, 60)
        client.send(start)
        for index in range(3):
            client.send(_part(button, big, index, b"x" * 512 * 1024))
        liar, start = _upload(button, "liar.yaml", 10, 1)
        client.send(start)
        client.send(_part(button, liar, 0, b"y" * 100_000))
        barrier, start = _upload(button, "barrier.yaml", 19, 1)  # arrives after the others
        client.send(start)
        client.send(_part(button, barrier, 0, b"scenario: [unclosed"))
        notices = wait_for(lambda: {k[1].split(":")[0] for k in view.page._notices
                                    if k[0] == "Upload refused"} >= {"big.yaml", "barrier.yaml"},
                           30, "both refusals") and list(view.page._notices)
        assert ("Upload refused", f"big.yaml: file too large ({size} bytes, at most "
                f"{MAX_UPLOAD_BYTES})", "red") in notices
        assert big not in states  # nothing of it was kept
        assert states[liar]["parts"] == {}  # its oversized part was dropped
        # the page was told the upload is over (its button works again)
        wait_for(lambda: big.encode() in client.received, 10, "the answer to the page")


# ------------------------------------------------------------------------------ serve


def test_a_token_beyond_loopback_by_default_and_on_request(tmp_path, caplog):
    def settings(host, token, hosts=()):
        return launch_settings(host, 0, tmp_path, None, "paper", token, hosts)

    with caplog.at_level(logging.WARNING, logger="learch_app.server"):
        assert settings("127.0.0.1", None).token is None
        assert settings("localhost", False).token is None
        assert not caplog.records
        first, second = settings("0.0.0.0", None).token, settings("127.0.0.1", True).token
        assert len(first) >= 40 and len(second) >= 40 and first != second
        assert not caplog.records
        assert settings("0.0.0.0", False).token is None
    (warning,) = caplog.records
    assert "without a token" in warning.getMessage() and str(tmp_path) in warning.getMessage()
    assert settings("0.0.0.0", None, ("Proxy.Example",)).allow_hosts == ("proxy.example",)


def test_a_bad_allow_host_is_one_line_and_status_2(tmp_path, capsys):
    assert main(["serve", "--port", "0", "--data", str(tmp_path), "--allow-host", "a b"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("learch-nav: error: --allow-host:")


def test_token_and_no_token_exclude_each_other(capsys):
    with pytest.raises(SystemExit) as stopped:
        main(["serve", "--token", "--no-token"])
    assert stopped.value.code == 2


@pytest.mark.slow
def test_serve_token_prints_an_address_with_the_token(tmp_path):
    import http.cookiejar
    import subprocess
    import sys

    process = subprocess.Popen(
        [sys.executable, "-m", "learch", "serve", "--token", "--port", "0", "--data",
         str(tmp_path), "--scenario", "simple-dynamic"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url, _ = served_url(process)
        base, _, token = url.partition("/?token=")
        assert base.startswith("http://localhost:") and len(token) >= 40
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(base, timeout=10)
        assert refused.value.code == 403
        opener = urllib.request.build_opener(
            urllib.request.HTTPCookieProcessor(http.cookiejar.CookieJar()))
        with opener.open(url, timeout=10) as response:
            assert response.status == 200 and token not in response.url
        with opener.open(base, timeout=10) as response:  # the cookie, without the token
            assert response.status == 200
    finally:
        process.terminate()
        process.wait(10)


def test_a_part_that_is_not_bytes_is_dropped_without_a_traceback(app, caplog):
    import msgspec

    before = set(app.views)
    with caplog.at_level(logging.WARNING), RawClient(app.port, f"/?token={TOKEN}") as client:
        (client_id,) = wait_for(lambda: tuple(set(app.views) - before)[:1], 30, "the client")
        view = app.views[client_id]
        button = view.saved.gui_upload._impl.uuid
        odd, start = _upload(button, "odd.yaml", 4, 1)
        client.send(start)
        client.send(msgspec.msgpack.encode({
            "type": "FileTransferPart", "source_component_uuid": button,
            "transfer_uuid": odd, "part_index": 0, "content": "text"}))
        barrier, start = _upload(button, "barrier.yaml", 19, 1)  # arrives after the others
        client.send(start)
        client.send(_part(button, barrier, 0, b"scenario: [unclosed"))
        wait_for(lambda: any(k[1].startswith("barrier.yaml") for k in view.page._notices), 30,
                 "the barrier's refusal")
        assert view.client.gui._current_file_upload_states[odd]["parts"] == {}
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR or r.exc_info]
