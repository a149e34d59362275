"""Two changes the app makes to viser 1.1.1 from outside, each checked when it is applied.

**The websocket's Origin check** (:mod:`app.origins`). viser serves its page and its
websocket with ``websockets.asyncio.server.serve(..., process_request=...)`` on its own
thread, while ``viser.ViserServer()`` is constructed, and offers no hook into the handshake.
:func:`guarded_server` replaces that function for the duration of the construction (under a
lock, so one server at a time) by a wrapper that puts the Origin check in front of viser's
``process_request``; a foreign origin gets ``403 Forbidden`` before viser sees the
connection. The wrapper records that it ran: if viser did not call it (a viser that serves
differently), the server is stopped and :func:`guarded_server` raises a
:class:`~learch.core.errors.UserError`: the app does not run without the check. A viser other
than :data:`VISER_CHECKED` gets a warning and the same check.

**Waking a client's sender on its own thread.** viser's message buffer calls
``asyncio.Event.set()`` on the thread that changed a handle (``AsyncMessageBuffer.push``).
That method is not thread-safe: it walks the event's waiters while the event loop's thread
adds and removes them, and about once in a thousand commands the walk raised ``RuntimeError:
deque mutated during iteration`` into the app's thread, cutting a redraw short and leaving
the client's sender asleep until the next message. :func:`wake_on_loop` turns the event of a
buffer into a :class:`LoopEvent`, whose ``set()`` from another thread is handed to the loop's
thread (``call_soon_threadsafe``), as the buffer already does for its second wake-up. A buffer
without the expected event is left as it is, with a warning (the race is rare and loses no
data).

**viser's own upload notice.** An upload button's page shows "File uploaded successfully"
once the bytes have arrived, whatever the app makes of them, so a refused upload showed it
beside the app's "Upload refused". The page names that notice ``upload-<transfer uuid>``;
:func:`track_uploads` records the transfer uuid of each upload as it starts (a second handler
of viser's ``FileTransferStartUpload`` message), and :func:`hide_upload_notice` removes the
notice of a client's last upload of a button (viser's ``RemoveNotificationMessage``) before
the app shows its own verdict.

**A tab id kept by the page** (DESIGN §6: drafts per tab). viser 1.1.1 opens its websocket
on ``/`` whatever the page's own address, and gives the server no way to tell a reloaded tab
from a new one. :func:`_tab_page` serves viser's ``index.html`` with a small script in front
of viser's own: it keeps a random id in the tab's ``sessionStorage`` (one per browser tab,
kept across reloads, never shared with another tab) and adds it to the websocket's address
as ``?tab=<id>`` (viser's page opens its websocket in a worker, told the address by a
``{"type": "set_server", "server": ...}`` message: the script rewrites that message); :func:`tab_id` reads it back from the handshake of a client. A page without
the script (or a hand-made client) has no id: :func:`tab_id` returns ``None`` and the app
gives that client a fresh one.

``tests/test_app_security.py`` checks the first two against the installed viser, and that it is the
version checked here.
"""

from __future__ import annotations

import asyncio
import contextlib
import gzip
import http
import logging
import re
import threading
import urllib.parse

import viser
import websockets.asyncio.server as ws_server
import websockets.datastructures
import websockets.http11

from app.origins import OriginPolicy
from learch.core.errors import UserError

logger = logging.getLogger(__name__)

VISER_CHECKED = "1.1.1"
"""The viser version these shims were written against and tested with."""
_construct_lock = threading.Lock()
_ORIGIN_SHOWN = 80
"""Characters of a refused Origin header quoted in the log."""


def _guard(process_request, policy: OriginPolicy):
    """viser's ``process_request`` with the Origin check of a websocket handshake in front."""

    def guarded(connection, request):
        headers = request.headers
        if headers.get("Upgrade", "").lower() == "websocket":
            origin = headers.get("Origin")
            port = connection.local_address[1]
            if not policy.allows(origin, port, headers.get("Host")):
                logger.warning("refused a websocket from origin %r: not this app's page",
                               str(origin)[:_ORIGIN_SHOWN])
                return connection.respond(http.HTTPStatus.FORBIDDEN,
                                          "Forbidden: this origin may not use the app.\n")
        return None if process_request is None else process_request(connection, request)

    return guarded


@contextlib.contextmanager
def _wrapped_serve(policy: OriginPolicy, engaged: list):
    original = ws_server.serve

    def serve(*args, process_request=None, **kwargs):
        engaged.append(True)
        return original(*args, process_request=_guard(_tab_page(process_request), policy),
                        **kwargs)

    ws_server.serve = serve
    try:
        yield
    finally:
        ws_server.serve = original


def guarded_server(host: str, port: int) -> viser.ViserServer:
    """A started viser server whose websocket only accepts this app's page (see above)."""
    if viser.__version__ != VISER_CHECKED:
        logger.warning("viser %s: the websocket Origin check was written for viser %s; "
                       "it is applied and checked", viser.__version__, VISER_CHECKED)
    engaged: list = []
    with _construct_lock, _wrapped_serve(OriginPolicy(host), engaged):
        server = viser.ViserServer(host=host, port=port, verbose=False)
    if not engaged:
        server.stop()
        raise UserError(f"viser {viser.__version__}: cannot install the websocket Origin "
                        f"check (written for viser {VISER_CHECKED}); install viser=="
                        f"{VISER_CHECKED}")
    wake_on_loop(server._websock_server.get_message_buffer())
    track_uploads(server)
    return server


TAB_PARAMETER = "tab"
TAB_ID = re.compile(r"[0-9a-f]{8,64}")
"""What :func:`tab_id` accepts; anything else is no id."""
TAB_SCRIPT = (
    "<script>(function(){var k='learch-nav-tab',s=window.sessionStorage,id=null;"
    "try{id=s.getItem(k);}catch(e){}"
    "if(!id||!/^[0-9a-f]{8,64}$/.test(id)){var b=new Uint8Array(16);"
    "window.crypto.getRandomValues(b);id=Array.from(b,function(v){"
    "return(v+256).toString(16).slice(1);}).join('');try{s.setItem(k,id);}catch(e){}}"
    "function tag(u){var a=new URL(u,window.location.href);"
    "a.searchParams.set('" + TAB_PARAMETER + "',id);return a.toString();}"
    "var post=Worker.prototype.postMessage;Worker.prototype.postMessage=function(d){"
    "if(d&&d.type==='set_server'&&typeof d.server==='string'){"
    "arguments[0]=Object.assign({},d,{server:tag(d.server)});}"
    "return post.apply(this,arguments);};})();</script>")
"""Run before viser's code: the tab's id (``sessionStorage``), added to every websocket."""


def _tab_page(process_request):
    """viser's ``process_request`` whose ``index.html`` starts with :data:`TAB_SCRIPT`."""

    def tabbed(connection, request):
        response = None if process_request is None else process_request(connection, request)
        path = request.path.partition("?")[0]
        if (response is None or path not in ("/", "/index.html")
                or response.status_code != http.HTTPStatus.OK):
            return response
        body = response.body
        if response.headers.get("Content-Encoding") == "gzip":
            body = gzip.decompress(body)
        head = body.find(b"<head>")
        if head < 0:
            logger.warning("viser %s: index.html without <head>; tabs get no id (drafts "
                           "are then kept per connection)", viser.__version__)
            return response
        at = head + len(b"<head>")
        body = body[:at] + TAB_SCRIPT.encode("ascii") + body[at:]
        headers = websockets.datastructures.Headers(response.headers)
        del headers["Content-Length"], headers["Content-Encoding"]
        headers["Content-Length"] = str(len(body))
        headers["Content-Encoding"] = "identity"
        headers["Cache-Control"] = "no-store"
        return websockets.http11.Response(response.status_code, response.reason_phrase,
                                          headers, body)

    return tabbed


def tab_id(server: viser.ViserServer, client: viser.ClientHandle) -> str | None:
    """The id the page of ``client`` keeps for its browser tab, or ``None`` (no such id in
    its websocket's address, or not one of :data:`TAB_ID`)."""
    connection = getattr(server._websock_server, "_live_connections", {}).get(
        client.client_id)
    request = getattr(connection, "request", None)
    if request is None:
        return None
    query = urllib.parse.parse_qs(request.path.partition("?")[2])
    values = query.get(TAB_PARAMETER, [])
    return values[0] if len(values) == 1 and TAB_ID.fullmatch(values[0]) else None


_uploads: dict[tuple[int, str], str] = {}
"""(client id, upload button uuid) -> transfer uuid of that button's last upload."""
_uploads_lock = threading.Lock()
HIDE_AGAIN_SECONDS = 0.5


def track_uploads(server: viser.ViserServer) -> None:
    """Record the transfer uuid of every upload as it starts (see the module docstring)."""
    from viser._messages import FileTransferStartUpload

    def started(client_id: int, message) -> None:
        with _uploads_lock:
            _uploads[(client_id, message.source_component_uuid)] = message.transfer_uuid

    server._websock_server.register_handler(FileTransferStartUpload, started)


def hide_upload_notice(client: viser.ClientHandle, button) -> bool:
    """Remove viser's "File uploaded successfully" of the last upload of ``button`` on
    ``client``'s page; ``False`` if no upload of it was recorded."""
    from viser._messages import RemoveNotificationMessage

    with _uploads_lock:
        transfer = _uploads.pop((client.client_id, button._impl.uuid), None)
    if transfer is None:
        return False
    message = RemoveNotificationMessage(f"upload-{transfer}")
    client._websock_connection.queue_message(message)
    # The page may show the notice only after this first removal arrives (both can come in
    # one batch of messages, before its effects run): remove it once more a little later.
    timer = threading.Timer(HIDE_AGAIN_SECONDS, client._websock_connection.queue_message,
                            (message,))
    timer.daemon = True
    timer.start()
    return True


class LoopEvent(asyncio.Event):
    """An :class:`asyncio.Event` of one event loop whose ``set()`` from any other thread
    runs on that loop's thread."""

    _home: asyncio.AbstractEventLoop | None = None

    def set(self) -> None:
        home = self._home
        try:
            running = asyncio.get_running_loop()
        except RuntimeError:
            running = None
        if home is None or running is home:
            super().set()
            return
        try:
            home.call_soon_threadsafe(asyncio.Event.set, self)
        except RuntimeError:  # the loop has closed: nobody is left waiting
            logger.debug("event set after its loop closed")


def wake_on_loop(buffer) -> bool:
    """Make ``buffer.message_event`` (a viser message buffer's) a :class:`LoopEvent` of
    ``buffer.event_loop``; ``False`` (and a warning) if the buffer is not as expected."""
    event = getattr(buffer, "message_event", None)
    loop = getattr(buffer, "event_loop", None)
    if type(event) is LoopEvent:
        return True
    if type(event) is not asyncio.Event or not isinstance(loop, asyncio.AbstractEventLoop):
        logger.warning("viser %s: a message buffer without the expected asyncio.Event; GUI "
                       "updates from threads may race (written for viser %s)",
                       viser.__version__, VISER_CHECKED)
        return False
    event._home = loop
    event.__class__ = LoopEvent
    return True


def wake_client_on_loop(client: viser.ClientHandle) -> bool:
    """:func:`wake_on_loop` for the message buffer of one client."""
    connection = getattr(client, "_websock_connection", None)
    if connection is None or not hasattr(connection, "get_message_buffer"):
        logger.warning("viser %s: a client without the expected message buffer",
                       viser.__version__)
        return False
    return wake_on_loop(connection.get_message_buffer())
