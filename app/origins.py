"""Which web pages may open the app's websocket (DESIGN §6): its own page, nothing else.

A browser lets any site a person visits open a websocket to ``127.0.0.1``, and sends the
site's address in the handshake's ``Origin`` header. As Jupyter does, the app accepts a
handshake only from its own page:

* an ``Origin`` of ``http(s)://<name>:<port>`` where ``<port>`` is the port the server listens
  on and ``<name>`` is one of the loopback spellings ``localhost``, ``127.0.0.1``, ``[::1]``,
  or the host given to ``--host`` (bound to a wildcard, ``0.0.0.0`` or ``::``: the host the
  request was sent to, its ``Host`` header, since the machine's names are not known);
* no ``Origin`` at all: browsers always send one on a websocket handshake, so a handshake
  without one comes from a program (a Python script, a test), which can already do anything
  the person running it can;
* ``null`` (sandboxed frames, ``file:`` pages), other schemes, names and ports are refused.

Pure functions of strings; :mod:`app.viser_shims` applies them to viser's handshake.
"""

from __future__ import annotations

import dataclasses
import urllib.parse

LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})
WILDCARD_HOSTS = frozenset({"", "0.0.0.0", "::"})
DEFAULT_PORTS = {"http": 80, "https": 443}


def _name_and_port(authority: str, scheme: str) -> tuple[str, int | None] | None:
    """``(host name, port)`` of ``scheme://authority``; ``None`` if it does not parse."""
    try:
        parts = urllib.parse.urlsplit(f"{scheme}://{authority}")
        port = parts.port
    except ValueError:
        return None
    if not parts.hostname or parts.username is not None or parts.path:
        return None
    return parts.hostname.lower(), port if port is not None else DEFAULT_PORTS.get(scheme)


@dataclasses.dataclass(frozen=True)
class OriginPolicy:
    """The origins allowed to open the websocket of a server bound to ``host``."""

    host: str
    """The host the server is bound to (``--host``)."""

    @property
    def served_name(self) -> str:
        return self.host.strip("[]").lower()

    def allows(self, origin: str | None, port: int, host_header: str | None = None) -> bool:
        """Whether a handshake with this ``Origin`` header may connect to ``port``."""
        if origin is None:
            return True
        scheme, sep, authority = origin.strip().partition("://")
        scheme = scheme.lower()
        if not sep or scheme not in DEFAULT_PORTS:
            return False
        parsed = _name_and_port(authority, scheme)
        if parsed is None:
            return False
        name, origin_port = parsed
        if origin_port != port:
            return False
        if name in LOOPBACK_NAMES:
            return True
        if self.served_name not in WILDCARD_HOSTS:
            return name == self.served_name
        requested = _name_and_port(host_header or "", "http")
        return requested is not None and requested[0] == name
