"""Which names the app answers to, and which pages may open its websocket (docs/design.md §6).

**The Host allow-list (DNS rebinding).** A page on ``evil.example`` can make its own name
resolve to ``127.0.0.1`` a moment after it loaded; from then on the browser counts the app as
that page's own site (same origin: the Origin check below cannot tell), and sends
``Host: evil.example:<port>``. As Jupyter does, every request (the page, its files and the
websocket) is answered only when its ``Host`` header names this machine:

* the loopback names ``localhost``, ``127.0.0.1``, ``::1``;
* the host given to ``--host`` (unless a wildcard, ``0.0.0.0`` or ``::``);
* the machine's own name (``socket.gethostname()``, and its first label), and the names given
  with ``--allow-host`` (a name the machine is reached by through a proxy or a DNS entry);
* any IP address written as such: a rebinding page always sends the name it was loaded from,
  and a browser sends an address only when it was asked for that address itself.

The port in the ``Host`` header is not checked (a proxy may change it).

**The Origin check.** A browser lets any site a person visits open a websocket to
``127.0.0.1``, and sends the site's address in the handshake's ``Origin`` header. The app
accepts a handshake only from its own page:

* an ``Origin`` of ``http(s)://<name>:<port>`` where ``<port>`` is the port the server listens
  on and ``<name>`` is a loopback name, the host given to ``--host``, or the name the request
  was sent to (its ``Host`` header, itself on the allow-list above);
* no ``Origin`` at all: browsers always send one on a websocket handshake, so a handshake
  without one comes from a program (a Python script, a test), which can already do anything
  the person running it can (beyond loopback it still needs the token, :mod:`learch_app.access`);
* ``null`` (sandboxed frames, ``file:`` pages), other schemes, names and ports are refused.

Pure functions of strings (and :func:`machine_names`); :mod:`learch_app.access` applies them to each
request, :mod:`learch_app.viser_shims` to viser's server.
"""

from __future__ import annotations

import dataclasses
import ipaddress
import re
import socket
import urllib.parse

from learch.core.errors import UserError, short

LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})
WILDCARD_HOSTS = frozenset({"", "0.0.0.0", "::"})
DEFAULT_PORTS = {"http": 80, "https": 443}
_HOST_NAME = re.compile(r"[a-z0-9]([a-z0-9_-]{0,62})(\.[a-z0-9]([a-z0-9_-]{0,62}))*\Z")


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


def is_address(name: str) -> bool:
    """Whether ``name`` is an IP address (IPv6 with or without brackets)."""
    try:
        ipaddress.ip_address(name.strip("[]"))
    except ValueError:
        return False
    return True


def is_loopback(host: str) -> bool:
    """Whether a server bound to ``host`` is reachable from this machine only."""
    name = host.strip("[]").lower()
    if name == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def host_name(name: str, option: str = "--allow-host") -> str:
    """``name`` as a Host allow-list entry (lower case, IPv6 without brackets);
    :class:`UserError` naming ``option`` if it is neither a host name nor an address."""
    entry = name.strip().lower().strip("[]").rstrip(".")
    if is_address(entry) or (len(entry) <= 253 and _HOST_NAME.match(entry)):
        return entry
    raise UserError(f"{option}: not a host name or address: {short(name)}")


def machine_names() -> frozenset[str]:
    """This machine's own name and its first label (``socket.gethostname()``, no lookup)."""
    name = socket.gethostname().lower().rstrip(".")
    return frozenset(n for n in (name, name.split(".")[0]) if n)


@dataclasses.dataclass(frozen=True)
class OriginPolicy:
    """The names a server bound to ``host`` answers to, and the origins allowed to open its
    websocket."""

    host: str
    """The host the server is bound to (``--host``)."""
    names: frozenset[str] = frozenset()
    """More names it answers to: the machine's own, ``--allow-host`` (:func:`host_name`)."""

    @property
    def served_name(self) -> str:
        return self.host.strip("[]").lower()

    def name_allowed(self, name: str) -> bool:
        """Whether a request sent to the host ``name`` (no port) may be answered."""
        name = name.strip("[]").lower()
        if name in LOOPBACK_NAMES or name in self.names or is_address(name):
            return True
        return self.served_name not in WILDCARD_HOSTS and name == self.served_name

    def host_allowed(self, host_header: str | None) -> bool:
        """Whether a request with this ``Host`` header may be answered (see above)."""
        requested = _name_and_port(host_header or "", "http")
        return requested is not None and self.name_allowed(requested[0])

    def allows(self, origin: str | None, port: int, host_header: str | None = None) -> bool:
        """Whether a handshake with this ``Origin`` (and ``Host``, if given: it must be on
        the allow-list) may connect to ``port``."""
        if host_header is not None and not self.host_allowed(host_header):
            return False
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
        if self.served_name not in WILDCARD_HOSTS and name == self.served_name:
            return True
        requested = _name_and_port(host_header or "", "http")
        return requested is not None and requested[0] == name
