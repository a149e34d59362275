"""The tab id the page keeps (learch_app.viser_shims, issue 18 item 1): viser's index.html is served
with the script in front, gzip or not, and the id is read back from a websocket's address.
The round trip through a real page (a reload keeps the id, another tab gets another) is in
tests/test_app_browser.py."""

from __future__ import annotations

import gzip
import types
import urllib.request

import pytest

from learch_app import viser_shims


@pytest.fixture(scope="module")
def server():
    server = viser_shims.guarded_server("127.0.0.1", 0)
    yield server
    server.stop()


@pytest.mark.parametrize("encoding", ["identity", "gzip"])
def test_the_page_starts_with_the_tab_script(server, encoding):
    request = urllib.request.Request(f"http://127.0.0.1:{server.get_port()}/",
                                     headers={"Accept-Encoding": encoding})
    with urllib.request.urlopen(request, timeout=10) as response:
        body = response.read()
        assert response.headers["Content-Length"] == str(len(body))
        if response.headers.get("Content-Encoding") == "gzip":
            body = gzip.decompress(body)
    head = body.index(b"<head>") + len(b"<head>")
    assert body[head:].startswith(viser_shims.TAB_SCRIPT.encode())
    assert body.count(b"learch-nav-tab") == 1


def fake(path):
    connection = types.SimpleNamespace(request=types.SimpleNamespace(path=path))
    server = types.SimpleNamespace(_websock_server=types.SimpleNamespace(
        _live_connections={3: connection}))
    return server, types.SimpleNamespace(client_id=3)


@pytest.mark.parametrize("path, expected", [
    ("/?tab=0123456789abcdef", "0123456789abcdef"),
    ("/", None),
    ("/?tab=../../etc", None),
    ("/?tab=ABCDEF0123456789", None),
    ("/?tab=0123456789abcdef&tab=fedcba9876543210", None),
])
def test_the_tab_id_is_read_from_the_websocket_address(path, expected):
    assert viser_shims.tab_id(*fake(path)) == expected
