"""Refuses websocket connections opened by other sites' pages (both servers' Origin check).

Binding 127.0.0.1 keeps other machines out, not other web pages: a page from any site, open
in the user's own browser, may run ``new WebSocket("ws://127.0.0.1:8080")`` and then read
and change what the app shows (labels included). Browsers put the page's origin in the
``Origin`` header of every websocket handshake, so the servers accept a handshake only from
the pages they serve themselves:

- ``http://127.0.0.1:PORT``, ``http://localhost:PORT``, ``http://[::1]:PORT``;
- ``http://HOST:PORT`` for the ``--host`` the server was bound to (unless it is a wildcard
  such as 0.0.0.0) and for the local address the connection arrived on (so
  ``--host 0.0.0.0`` works when the page is opened by IP address);
- every origin given with ``--allow-origin`` (e.g. another host name, or an https
  proxy in front of the server).

A handshake without an ``Origin`` header is accepted: browsers always send one, so it comes
from a program (a script on a machine that can reach the port), which this check is not
about; what may reach the port at all is decided by ``--host``. ``Origin: null`` (sandboxed
frames, ``file:`` pages) is refused. A refused handshake gets HTTP 403; the server prints
one WARNING line per refused origin.

How it hooks into viser 1.1: ``viser.ViserServer()`` starts its websocket server before it
returns (``viser.infra.WebsockServer`` calls ``websockets.asyncio.server.serve`` from a
background thread, with a ``process_request`` that serves the client's files and lets
websocket upgrades through). :meth:`OriginGuard.start` builds the server while
``websockets.asyncio.server.serve`` is wrapped so that our check runs after viser's
``process_request`` on every request it lets through, then puts ``serve`` back. A lock
serialises guarded starts, and a server that did not start through the wrapper is
stopped and refused (fail closed) rather than served unguarded.
"""

from __future__ import annotations

import http
import inspect
import ipaddress
import threading
from collections.abc import Callable, Iterable, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, TypeVar
from urllib.parse import urlsplit

from cadon_viz.errors import OptionError

if TYPE_CHECKING:
    from collections.abc import Iterator

    from websockets.asyncio.server import ServerConnection
    from websockets.http11 import Request, Response

Origin = tuple[str, str, int]
"""A normalised origin: (scheme, host without brackets, port), lower case."""

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
WILDCARD_HOSTS = frozenset({"", "0.0.0.0", "::", "*"})
DEFAULT_PORTS = {"http": 80, "https": 443}

T = TypeVar("T")
_START_LOCK = threading.Lock()


def parse_origin(text: str) -> Origin | None:
    """The normalised form of an ``Origin`` header, or None when it is not one.

    Args:
        text: The header's value, e.g. ``http://127.0.0.1:8080``.

    Returns:
        ``(scheme, host, port)`` with the scheme's default port filled in; None for
        ``null``, a scheme other than http/https, a missing host, a bad port, or anything
        after the port (an origin has no path, query, fragment or user name).
    """
    try:
        parts = urlsplit(text.strip())
        port = parts.port
    except ValueError:
        return None
    scheme = parts.scheme.lower()
    if scheme not in DEFAULT_PORTS or not parts.hostname:
        return None
    if parts.path or parts.query or parts.fragment or "@" in parts.netloc:
        return None
    return scheme, parts.hostname.lower(), port if port is not None else DEFAULT_PORTS[scheme]


def check_allow_origins(values: Iterable[str], option: str = "--allow-origin") -> tuple[Origin,
                                                                                         ...]:
    """Checks origins given on the command line; returns them normalised.

    Args:
        values: Origins such as ``http://myhost:8080`` (a trailing ``/`` is accepted).
        option: The option named in the error.

    Raises:
        OptionError: naming ``option`` and the first value that is not an origin.
    """
    found = []
    for value in values:
        text = value.strip()
        origin = parse_origin(text[:-1] if text.endswith("/") else text)
        if origin is None:
            raise OptionError(option, f"{value!r} is not an origin: give scheme://host[:port] "
                                      f"with scheme http or https, e.g. http://myhost:8080")
        found.append(origin)
    return tuple(found)


def _host(host: str) -> str | None:
    """``host`` as an origin's host (no brackets, IPv4-mapped IPv6 unmapped), or None for a
    wildcard address, which no page can have as its origin."""
    host = host.strip().lower().removeprefix("[").removesuffix("]")
    if host in WILDCARD_HOSTS:
        return None
    try:
        ip = ipaddress.ip_address(host)
    except ValueError:
        return host
    if ip.is_unspecified:
        return None
    mapped = getattr(ip, "ipv4_mapped", None)
    return str(mapped or ip)


def allowed_origins(port: int, hosts: Iterable[str] = (),
                    extra: Iterable[Origin] = ()) -> frozenset[Origin]:
    """The origins whose pages may open a websocket to a server on ``port``.

    Args:
        port: The port the server listens on.
        hosts: Further host names or addresses of the server (the bound ``--host``, the
            address a connection arrived on); wildcard addresses are skipped.
        extra: Normalised origins added by the user (:func:`check_allow_origins`).

    Returns:
        The loopback origins and ``http://HOST:port`` for each of ``hosts``, plus ``extra``.
    """
    names = {h for h in map(_host, (*LOOPBACK_HOSTS, *hosts)) if h is not None}
    return frozenset({("http", name, port) for name in names} | set(extra))


def origin_allowed(origin: str | None, port: int, hosts: Iterable[str] = (),
                   extra: Iterable[Origin] = ()) -> bool:
    """Whether a websocket handshake carrying ``origin`` is accepted (the pure decision).

    Args:
        origin: The ``Origin`` header, or None when the request has none (not a browser:
            accepted, see the module's docstring).
        port: The port the server listens on.
        hosts: As in :func:`allowed_origins`.
        extra: As in :func:`allowed_origins`.
    """
    if origin is None:
        return True
    parsed = parse_origin(origin)
    return parsed is not None and parsed in allowed_origins(port, hosts, extra)


class OriginGuard:
    """The Origin check of one server, as a websockets ``process_request`` step.

    Args:
        host: The host the server is bound to (``--host``).
        allow: Further origins to accept (``--allow-origin``), as typed.
        warn: Called with a one-line message when an origin is refused the first time.

    Raises:
        OptionError: naming ``--allow-origin`` when one of ``allow`` is not an origin.
    """

    def __init__(self, host: str, allow: Sequence[str] = (),
                 warn: Callable[[str], None] | None = None):
        self.host = host
        self.extra = check_allow_origins(allow)
        self.warn = warn or (lambda line: print(line, flush=True))
        self.refused: set[str] = set()
        self.installed = False

    def check(self, connection: ServerConnection, request: Request) -> Response | None:
        """A 403 response for a handshake from a foreign origin, else None (go on)."""
        values = request.headers.get_all("Origin")
        origin = values[0] if len(values) == 1 else None
        local = connection.local_address  # (address, port, ...) the connection arrived on
        if local is not None and len(values) <= 1 and origin_allowed(
                origin, int(local[1]), (self.host, str(local[0])), self.extra):
            return None
        shown = origin if len(values) <= 1 else ", ".join(values)
        if shown not in self.refused:
            self.refused.add(shown)
            self.warn(f"WARNING refused a websocket from the page at {shown!r}: not this "
                      f"server's page (add --allow-origin {shown} if you trust it)")
        return connection.respond(http.HTTPStatus.FORBIDDEN,
                                  "Forbidden: websocket from a page of another origin.\n")

    def wrap(self, inner: Callable[..., Any] | None) -> Callable[..., Any]:
        """``inner`` (viser's ``process_request``) followed by :meth:`check` on each request
        that ``inner`` lets through to the websocket handshake."""

        def process_request(connection: ServerConnection, request: Request) -> Any:
            result = inner(connection, request) if inner is not None else None
            if inspect.isawaitable(result):
                async def then() -> Response | None:
                    response = await result
                    return response if response is not None else self.check(connection, request)

                return then()
            return result if result is not None else self.check(connection, request)

        return process_request

    @contextmanager
    def _patched(self) -> Iterator[None]:
        import websockets.asyncio.server as ws

        original = ws.serve

        def serve(handler: Any, *args: Any, process_request: Any = None, **kwargs: Any) -> Any:
            self.installed = True
            return original(handler, *args, process_request=self.wrap(process_request),
                            **kwargs)

        ws.serve = serve  # type: ignore[assignment,misc]
        try:
            yield
        finally:
            ws.serve = original  # type: ignore[misc]

    def start(self, make_server: Callable[[], T]) -> T:
        """Calls ``make_server`` (e.g. ``lambda: viser.ViserServer(...)``, which is listening
        when it returns) with the check installed in its websocket server.

        Raises:
            RuntimeError: when the server did not start through
                ``websockets.asyncio.server.serve`` (another viser version); it is stopped.
        """
        with _START_LOCK, self._patched():
            server = make_server()
        if not self.installed:
            stop = getattr(server, "stop", None)
            if callable(stop):
                stop()
            raise RuntimeError("the websocket server did not start through "
                               "websockets.asyncio.server.serve: cannot check Origin headers")
        return server
