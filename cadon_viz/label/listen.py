"""Checks that ``cadon-label serve`` can listen where it is asked to, before it starts.

viser quietly moves to the next port when the one asked for is taken; a labelling
server that a second person opens at the printed address must not be another one.
"""

from __future__ import annotations

import errno
import socket

from cadon_viz.errors import OptionError


def check_listen(host: str, port: int) -> None:
    """Raises :class:`~cadon_viz.errors.OptionError` naming the option when ``host:port``
    cannot be bound.

    Args:
        host: Interface address or name.
        port: TCP port, 1 to 65535.
    """
    if not 1 <= port <= 65535:
        raise OptionError("--port", f"{port} is not a TCP port (1 to 65535)")
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as e:
        raise OptionError("--host", f"{host!r} is not an address of this machine "
                                     f"({e.strerror})") from None
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(address)
        except OSError as e:
            if e.errno == errno.EADDRINUSE:
                raise OptionError("--port", f"{port} is already in use on {host} (stop the "
                                             "other server, or pass another --port)") from None
            if e.errno == errno.EADDRNOTAVAIL:
                raise OptionError("--host", f"{host} is not an address of this "
                                             "machine") from None
            raise OptionError("--port", f"cannot listen on {host}:{port}: "
                                         f"{e.strerror or e}") from None
