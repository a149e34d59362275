"""Who may use the app, and what it accepts from them (docs/design.md §6), as Jupyter does.

**The token.** Bound beyond loopback (``serve --host 0.0.0.0``), anyone who can reach the
machine could drive the app and write to its data folder. ``serve`` then makes a token for
that launch (``secrets.token_urlsafe``) and prints the address with it
(``http://host:port/?token=...``). A request without the token is refused (``403``): the page,
its files and the websocket. The token is accepted

* in the address (``?token=...``): the page then answers with a redirect to the same address
  without it (so it does not stay in the address bar) and sets a cookie,
  ``learch-nav-token-<port>`` (``HttpOnly``, ``SameSite=Lax``, for this browser session), which
  lets in that browser's later requests: the websocket, a reload, another tab;
* in an ``Authorization: token <token>`` header (programs).

The token is compared in constant time. ``serve --token`` asks for one on loopback too
(anyone with an account on the machine can reach ``127.0.0.1``); ``--no-token`` goes without
it beyond loopback, with a warning.

**Every request**, with or without a token, is refused when it repeats a header the server
reads once (``400``: two ``Origin`` headers used to make a ``500``), when its ``Host`` is not
one of the machine's names (``403``, against DNS rebinding, :mod:`learch_app.origins`), and, for
the websocket, when its ``Origin`` is not the app's own page (``403``).

**Uploads** (:class:`UploadGate`): viser's page announces a file (name, size, number of parts)
before sending its parts; an announced size over the limit is refused at once, before any
part is kept, as are parts beyond the announced size and more than a few uploads at a time.

Pure: strings and numbers in, verdicts out; :mod:`learch_app.viser_shims` applies them to viser.
"""

from __future__ import annotations

import dataclasses
import hmac
import http
import urllib.parse
from collections.abc import Iterable

from learch_app.origins import OriginPolicy

COOKIE = "learch-nav-token-{port}"
"""The cookie that carries the token, by port (cookies are shared by every port of a host)."""
SINGLE_HEADERS = ("host", "origin", "authorization", "upgrade", "accept-encoding")
"""Headers the server (or viser behind it) reads as one value."""
MAX_MESSAGE_BYTES = 1 << 20
"""The largest websocket message the app accepts: viser's page sends uploads in parts of
512 KiB and everything else in small messages (viser itself allowed 50 MB)."""
UPLOADS_AT_ONCE = 4
"""Uploads a connection may have in progress (announced, not all parts arrived)."""
_SHOWN = 80
"""Characters of a refused header quoted in the log."""

NO_TOKEN = ("Forbidden: this app needs the token of its launch. Open the address "
            "`learch-nav serve` printed (it ends in ?token=...).\n")
BAD_HOST = ("Forbidden: this server does not answer to that name. To reach it by that "
            "name, start it with `learch-nav serve --allow-host NAME`.\n")
BAD_ORIGIN = "Forbidden: this origin may not use the app.\n"


@dataclasses.dataclass(frozen=True)
class Verdict:
    """What to do with one HTTP request: pass it to viser (``status is None``) or answer it
    with ``status``, ``body`` and ``headers``; ``log``: why, for the server's log."""

    status: http.HTTPStatus | None = None
    body: str = ""
    headers: tuple[tuple[str, str], ...] = ()
    log: str | None = None


PASS = Verdict()


def _clip(value: str) -> str:
    return repr(value[:_SHOWN]) + ("..." if len(value) > _SHOWN else "")


def same_token(given: str | None, token: str) -> bool:
    """Whether ``given`` is ``token``, compared in constant time."""
    if given is None:
        return False
    return hmac.compare_digest(given.encode("utf-8", "replace"), token.encode("utf-8"))


def cookie_value(cookie_headers: Iterable[str], name: str) -> str | None:
    """The value of the cookie ``name`` in ``Cookie`` headers (the last one if repeated)."""
    found = None
    for header in cookie_headers:
        for pair in header.split(";"):
            key, sep, value = pair.strip().partition("=")
            if sep and key == name:
                found = value.strip().strip('"')
    return found


def split_token(path: str) -> tuple[str, list[str]]:
    """``path`` without its ``token`` query parameters, and their values."""
    base, sep, query = path.partition("?")
    kept, tokens = [], []
    for part in query.split("&") if sep else ():
        key, _, value = part.partition("=")
        if urllib.parse.unquote_plus(key) == "token":
            tokens.append(urllib.parse.unquote_plus(value))
        elif part:
            kept.append(part)
    base = "/" + base.lstrip("/")  # never "//name": a redirect there would leave the app
    return (base + "?" + "&".join(kept) if kept else base), tokens


@dataclasses.dataclass(frozen=True)
class Access:
    """What a server lets in: its names and origins, and the token of its launch (or
    ``None``: no token asked)."""

    origins: OriginPolicy
    token: str | None = None

    def judge(self, path: str, headers: Iterable[tuple[str, str]], port: int) -> Verdict:
        """The verdict on one request for ``path`` with these (raw, repeatable) headers,
        received on ``port`` (see the module docstring)."""
        values: dict[str, list[str]] = {}
        for name, value in headers:
            values.setdefault(name.lower(), []).append(value)
        repeated = [name for name in SINGLE_HEADERS if len(values.get(name, ())) > 1]
        if repeated:
            return Verdict(http.HTTPStatus.BAD_REQUEST,
                           f"Bad request: more than one {repeated[0]} header.\n",
                           log=f"refused a request with {len(values[repeated[0]])} "
                               f"{repeated[0]} headers")
        host = (values.get("host") or [None])[0]
        if host is None:
            return Verdict(http.HTTPStatus.BAD_REQUEST, "Bad request: no Host header.\n",
                           log="refused a request without a Host header")
        if not self.origins.host_allowed(host):
            return Verdict(http.HTTPStatus.FORBIDDEN, BAD_HOST,
                           log=f"refused a request for host {_clip(host)}: not a name "
                               f"of this machine (--allow-host adds one)")
        websocket = (values.get("upgrade") or [""])[0].lower() == "websocket"
        if self.token is not None:
            verdict = self._token_verdict(path, values, port, websocket)
            if verdict is not PASS:
                return verdict
        origin = (values.get("origin") or [None])[0]
        if websocket and not self.origins.allows(origin, port, host):
            return Verdict(http.HTTPStatus.FORBIDDEN, BAD_ORIGIN,
                           log=f"refused a websocket from origin {_clip(str(origin))}: not "
                               f"this app's page")
        return PASS

    def _token_verdict(self, path: str, values: dict[str, list[str]], port: int,
                       websocket: bool) -> Verdict:
        assert self.token is not None
        rest, in_path = split_token(path)
        if any(same_token(given, self.token) for given in in_path):
            if websocket:
                return PASS
            cookie = (f"{COOKIE.format(port=port)}={self.token}; Path=/; HttpOnly; "
                      f"SameSite=Lax")
            return Verdict(http.HTTPStatus.FOUND, "",
                           (("Location", rest), ("Set-Cookie", cookie)))
        scheme, _, given = (values.get("authorization") or [""])[0].strip().partition(" ")
        if scheme.lower() == "token" and same_token(given.strip(), self.token):
            return PASS
        if same_token(cookie_value(values.get("cookie", ()), COOKIE.format(port=port)),
                      self.token):
            return PASS
        what = "websocket" if websocket else "request"
        return Verdict(http.HTTPStatus.FORBIDDEN, NO_TOKEN,
                       log=f"refused a {what} without this launch's token"
                           + (" (a wrong one)" if in_path else ""))


@dataclasses.dataclass
class UploadGate:
    """The uploads of one websocket connection: which announced files and parts to let
    through to viser. Not thread-safe: one connection's messages arrive in order."""

    limit: int
    """Bytes of one uploaded file."""
    at_once: int = UPLOADS_AT_ONCE
    _left: dict[str, int] = dataclasses.field(default_factory=dict)
    """Transfer -> bytes still to come, for the uploads in progress."""

    def start(self, transfer: object, size: object, parts: object) -> str | None:
        """An announced upload: ``None`` if it may go on, else why not (for the page)."""
        if not isinstance(transfer, str) or not all(
                type(n) is int and n >= 0 for n in (size, parts)):
            return "not an upload viser's page would send"
        assert isinstance(size, int) and isinstance(parts, int)
        if size > self.limit:
            return f"file too large ({size} bytes, at most {self.limit})"
        if parts > size or (parts == 0) != (size == 0) or transfer in self._left:
            return "not an upload viser's page would send"
        if size == 0:  # nothing to wait for
            return None
        if len(self._left) >= self.at_once:
            return f"more than {self.at_once} uploads at once"
        self._left[transfer] = size
        return None

    def part(self, transfer: object, size: int) -> bool:
        """Whether a part of ``size`` bytes of ``transfer`` may go on: only parts of an
        admitted upload, up to its announced size (beyond it the upload is dropped)."""
        left = self._left.get(transfer) if isinstance(transfer, str) else None
        if left is None:
            return False
        left -= size
        if left <= 0:
            del self._left[transfer]
        else:
            self._left[transfer] = left
        return left >= 0
