"""Clients of the app without a browser, for the serving tests: a raw HTTP request with the
headers given and nothing else (two ``Host`` headers, a rebinding ``Host``...), a websocket
handshake, and a viser client that reports a camera and keeps what it receives. Everything
goes to 127.0.0.1."""

from __future__ import annotations

import socket
import threading

import msgspec
import viser
import zstandard
from viser._messages import ViewerCameraMessage
from websockets.sync.client import connect

SUBPROTOCOL = f"viser-v{viser.__version__}"
WEBSOCKET_HEADERS = (("Upgrade", "websocket"), ("Connection", "Upgrade"),
                     ("Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="),
                     ("Sec-WebSocket-Version", "13"), ("Sec-WebSocket-Protocol", SUBPROTOCOL))


def raw_request(port: int, headers, path: str = "/", websocket: bool = False):
    """``(status, headers as a dict of lists, body start)`` of a GET to 127.0.0.1 with
    exactly these headers (plus a websocket upgrade's)."""
    lines = [f"GET {path} HTTP/1.1", *(f"{k}: {v}" for k, v in headers)]
    if websocket:
        lines += [f"{k}: {v}" for k, v in WEBSOCKET_HEADERS]
    with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
        sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode("latin-1"))
        data = b""
        while b"\r\n\r\n" not in data:
            chunk = sock.recv(65536)
            if not chunk:
                break
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    status_line, *header_lines = head.decode("latin-1").split("\r\n")
    found: dict[str, list[str]] = {}
    for line in header_lines:
        name, _, value = line.partition(":")
        found.setdefault(name.strip().lower(), []).append(value.strip())
    return int(status_line.split()[1]), found, body


def handshake(port: int, origin: str | None, path: str = "/", headers=None):
    return connect(f"ws://127.0.0.1:{port}{path}", origin=origin, subprotocols=[SUBPROTOCOL],
                   open_timeout=10, additional_headers=headers)


def encode(message) -> bytes:
    """A viser message as the page sends it."""
    return msgspec.msgpack.encode(message.as_serializable_dict())


class RawClient:
    """A viser client without a browser: connects, reports a camera (viser's sign that a
    client has arrived), sends what it is given (:meth:`send`) and keeps the messages it
    receives (each frame's msgpack part, decompressed)."""

    def __init__(self, port: int, path: str = "/", headers=None):
        self.port, self.path, self.headers = port, path, headers
        self.received = bytearray()
        self._outbox: list[bytes] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> "RawClient":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(10)

    def send(self, data: bytes) -> None:
        with self._lock:
            self._outbox.append(data)

    def _run(self) -> None:
        camera = ViewerCameraMessage((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 5.0), 1.0, 0.01, 100.0,
                                     600, 800, (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
        with handshake(self.port, f"http://localhost:{self.port}", self.path,
                       self.headers) as websocket:
            websocket.send(encode(camera))
            while not self._stop.is_set():
                with self._lock:
                    outbox, self._outbox = self._outbox, []
                for data in outbox:
                    websocket.send(data)
                try:
                    frame = websocket.recv(timeout=0.05)
                except TimeoutError:
                    continue
                size, packed = (int.from_bytes(frame[i:i + 8], "little") for i in (0, 8))
                self.received += zstandard.ZstdDecompressor().decompress(
                    frame[16:16 + packed], max_output_size=size)
