"""The changes the app makes to viser 1.1.1 from outside, each checked when it is applied.

**Every request passes the app's gate** (:mod:`learch_app.access`, :mod:`learch_app.origins`): one
``Host``, ``Origin``... each, a ``Host`` naming this machine, the launch's token when one is
asked, and the page's own ``Origin`` for the websocket. viser serves its page and its
websocket with ``websockets.asyncio.server.serve(..., process_request=...)`` on its own
thread, while ``viser.ViserServer()`` is constructed, and offers no hook into the handshake.
:func:`guarded_server` replaces that function for the duration of the construction (under a
lock, so one server at a time) by a wrapper that puts the gate in front of viser's
``process_request`` (a refused request gets its ``400``/``403`` before viser sees it), lowers
the largest message accepted from 50 MB to :data:`learch_app.access.MAX_MESSAGE_BYTES` (a larger one
closes the connection, code 1009), and makes each connection a :class:`GatedConnection`
(websockets' ``create_connection``), whose ``recv`` hands viser only the messages the
connection's :class:`~learch_app.access.UploadGate` lets through: an upload announced over the limit
is refused at once (its parts are dropped as they arrive, nothing is kept), and the page is
told (``on_upload_refused``). A message that is not a viser message closes the connection
(code 1007) instead of a traceback in viser's reader. The wrapper records that it ran: if
viser did not call it (a viser that serves differently), the server is stopped and
:func:`guarded_server` raises a :class:`~learch.core.errors.UserError`: the app does not run
without the gate. A viser other than :data:`VISER_CHECKED` gets a warning and the same gate.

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
the app shows its own verdict. An upload the gate refuses at its announcement is answered as
finished (so the page's button is enabled again) and its notice removed the same way.

**A tab id kept by the page** (docs/design.md §6: drafts per tab). viser 1.1.1 opens its websocket
on ``/`` whatever the page's own address, and gives the server no way to tell a reloaded tab
from a new one. :func:`_tab_page` serves viser's ``index.html`` with a small script in front
of viser's own: it keeps a random id in the tab's ``sessionStorage`` (one per browser tab,
kept across reloads, never shared with another tab) and adds it to the websocket's address
as ``?tab=<id>`` (viser's page opens its websocket in a worker, told the address by a
``{"type": "set_server", "server": ...}`` message: the script rewrites that message); :func:`tab_id` reads it back from the handshake of a client. A page without
the script (or a hand-made client) has no id: :func:`tab_id` returns ``None`` and the app
gives that client a fresh one.

``tests/test_app_security.py`` and ``tests/test_app_access.py`` check these against the
installed viser, and that it is the version checked here.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import gzip
import http
import logging
import re
import sys
import threading
import urllib.parse
from typing import Callable

import viser
import websockets.asyncio.server as ws_server
import websockets.datastructures
import websockets.http11
from viser._messages import (FileTransferPart, FileTransferPartAck, FileTransferStartUpload,
                             Message, RemoveNotificationMessage)

from learch_app.access import MAX_MESSAGE_BYTES, Access, UploadGate
from learch_app.origins import OriginPolicy, machine_names
from learch.core.errors import UserError

logger = logging.getLogger(__name__)

VISER_CHECKED = "1.1.1"
"""The viser version these shims were written against and tested with."""
_construct_lock = threading.Lock()
_NAME_SHOWN = 80
"""Characters of a refused upload's file name shown on the page and in the log."""
UploadRefused = Callable[[viser.ClientHandle, str, str], None]
"""``(client, file name, reason)``: told on a thread of its own."""


def _guard(process_request, access: Access):
    """viser's ``process_request`` with the app's gate in front (:meth:`Access.judge`)."""

    def guarded(connection, request):
        verdict = access.judge(request.path, request.headers.raw_items(),
                               connection.local_address[1])
        if verdict.status is None:
            return None if process_request is None else process_request(connection, request)
        if verdict.log:
            logger.warning("%s", verdict.log)
        response = connection.respond(verdict.status, verdict.body)
        for name, value in verdict.headers:
            response.headers[name] = value
        return response

    return guarded


class GatedConnection(ws_server.ServerConnection):
    """A websocket connection whose :meth:`recv` gives viser only the messages its
    :class:`UploadGate` lets through (see the module docstring)."""

    def __init__(self, *args, upload_limit: int, refuse: Callable, **kwargs):
        super().__init__(*args, **kwargs)
        self.uploads = UploadGate(upload_limit)
        self._refuse = refuse
        """``refuse(connection, announcement, reason)``, on the event loop's thread."""

    async def recv(self, decode: bool | None = None):
        while True:
            data = await super().recv(decode)
            if not isinstance(data, bytes):
                logger.warning("closed a websocket that sent text: viser's page sends binary")
                await self.close(1003, "binary messages only")
                continue
            try:
                message = Message.deserialize(data)
            except Exception as error:  # noqa: BLE001 - anything a hostile client can send
                logger.warning("closed a websocket that sent a message viser cannot read "
                               "(%s)", type(error).__name__)
                await self.close(1007, "not a viser message")
                continue
            if isinstance(message, FileTransferStartUpload):
                reason = self.uploads.start(message.transfer_uuid, message.size_bytes,
                                            message.part_count)
                if reason is not None:
                    self._refuse(self, message, reason)
                    continue
            elif isinstance(message, FileTransferPart):
                content = message.content
                if not isinstance(content, bytes) or not self.uploads.part(
                        message.transfer_uuid, len(content)):
                    continue
            return data


@contextlib.contextmanager
def _wrapped_serve(access: Access, engaged: list, create_connection: Callable):
    original = ws_server.serve

    def serve(*args, process_request=None, **kwargs):
        engaged.append(True)
        kwargs.update(max_size=MAX_MESSAGE_BYTES, create_connection=create_connection)
        return original(*args, process_request=_guard(_tab_page(process_request), access),
                        **kwargs)

    ws_server.serve = serve
    try:
        yield
    finally:
        ws_server.serve = original


def guarded_server(host: str, port: int, access: Access | None = None,
                   upload_limit: int | None = None,
                   on_upload_refused: UploadRefused | None = None) -> viser.ViserServer:
    """A started viser server behind the app's gate (see above): ``access`` (default: no
    token, this machine's names), uploads of at most ``upload_limit`` bytes (default: no
    limit but the announced size), ``on_upload_refused`` told of each refused one."""
    if viser.__version__ != VISER_CHECKED:
        logger.warning("viser %s: the app's request gate was written for viser %s; it is "
                       "applied and checked", viser.__version__, VISER_CHECKED)
    if access is None:
        access = Access(OriginPolicy(host, machine_names()))
    engaged: list = []
    servers: list[viser.ViserServer] = []
    refuse = functools.partial(_refuse_upload, servers, on_upload_refused)
    create_connection = functools.partial(
        GatedConnection, refuse=refuse,
        upload_limit=sys.maxsize if upload_limit is None else upload_limit)
    with _construct_lock, _wrapped_serve(access, engaged, create_connection):
        server = viser.ViserServer(host=host, port=port, verbose=False)
    if not engaged:
        server.stop()
        raise UserError(f"viser {viser.__version__}: cannot install the app's request gate "
                        f"(written for viser {VISER_CHECKED}); install viser=="
                        f"{VISER_CHECKED}")
    servers.append(server)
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


def _refuse_upload(servers: list, told: UploadRefused | None, connection, announcement,
                   reason: str) -> None:
    """An upload refused at its announcement: log it and, off the event loop, answer it as
    finished, remove its notice and tell ``told``."""
    name = announcement.filename if isinstance(announcement.filename, str) else "upload"
    name = name.replace("\\", "/").rsplit("/", 1)[-1] or "upload"
    if len(name) > _NAME_SHOWN:
        name = name[:_NAME_SHOWN - 1] + "…"
    server = servers[0] if servers else None
    client_id = None if server is None else next(
        (i for i, c in server._websock_server._live_connections.items() if c is connection),
        None)
    logger.warning("client %s: refused the upload of %r: %s", client_id, name, reason)
    if client_id is None:
        return

    def answer() -> None:
        client = server.get_clients().get(client_id)
        if client is None:
            return
        size = announcement.size_bytes if type(announcement.size_bytes) is int else 0
        try:
            client._websock_connection.queue_message(FileTransferPartAck(
                announcement.source_component_uuid, str(announcement.transfer_uuid), size,
                size))
            _remove_notice(client, str(announcement.transfer_uuid))
            if told is not None:
                told(client, name, reason)
        except Exception:  # the refusal stands; the page was not told (the log says why)
            logger.exception("client %s: the refused upload could not be shown", client_id)

    asyncio.get_running_loop().run_in_executor(None, answer)


_uploads: dict[tuple[int, str], str] = {}
"""(client id, upload button uuid) -> transfer uuid of that button's last upload."""
_uploads_lock = threading.Lock()
HIDE_AGAIN_SECONDS = 0.5


def track_uploads(server: viser.ViserServer) -> None:
    """Record the transfer uuid of every upload as it starts (see the module docstring)."""
    def started(client_id: int, message) -> None:
        with _uploads_lock:
            _uploads[(client_id, message.source_component_uuid)] = message.transfer_uuid

    server._websock_server.register_handler(FileTransferStartUpload, started)


def hide_upload_notice(client: viser.ClientHandle, button) -> bool:
    """Remove viser's "File uploaded successfully" of the last upload of ``button`` on
    ``client``'s page; ``False`` if no upload of it was recorded."""
    with _uploads_lock:
        transfer = _uploads.pop((client.client_id, button._impl.uuid), None)
    if transfer is None:
        return False
    _remove_notice(client, transfer)
    return True


def _remove_notice(client: viser.ClientHandle, transfer: str) -> None:
    """Remove the upload notice of ``transfer`` from ``client``'s page, now and once more a
    little later."""
    message = RemoveNotificationMessage(f"upload-{transfer}")
    client._websock_connection.queue_message(message)
    # The page may show the notice only after this first removal arrives (both can come in
    # one batch of messages, before its effects run): remove it once more a little later.
    timer = threading.Timer(HIDE_AGAIN_SECONDS, client._websock_connection.queue_message,
                            (message,))
    timer.daemon = True
    timer.start()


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
