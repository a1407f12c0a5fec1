"""Checks that a server can listen on ``--host`` and ``--port`` before it starts.

viser moves on to the next port when the one asked for is taken, and a port out of
range or an address this machine does not have fails inside its server thread, which
then hangs. Checking first turns each into one message naming the option.
"""

from __future__ import annotations

import errno
import socket

from cadon_viz.errors import OptionError

MAX_PORT = 65535


def check_port(port: int) -> None:
    """Raises :class:`OptionError` unless ``port`` is a TCP port (1 to 65535)."""
    if not 1 <= port <= MAX_PORT:
        raise OptionError("--port", f"{port} is not a TCP port (1 to {MAX_PORT})")


def bind_error(host: str, port: int, error: OSError) -> OptionError:
    """The message for a failed bind to ``host:port``, naming the option at fault."""
    if error.errno == errno.EADDRINUSE:
        return OptionError("--port", f"{port} is already in use on {host} (stop the other "
                                     f"server, or pass another --port)")
    if error.errno == errno.EADDRNOTAVAIL:
        return OptionError("--host", f"{host} is not an address of this machine")
    if error.errno == errno.EACCES:
        return OptionError("--port", f"{port} needs privileges on this machine (use a port "
                                     f"above 1023)")
    return OptionError("--host", f"cannot listen on {host}:{port} ({error.strerror or error})")


def check_listen(host: str, port: int) -> None:
    """Raises :class:`OptionError` naming ``--host`` or ``--port`` when a server could not
    listen on ``host:port`` (bad port, unknown name, foreign address, port taken)."""
    check_port(port)
    try:
        family, kind, proto, _, address = socket.getaddrinfo(
            host, port, type=socket.SOCK_STREAM)[0]
    except (socket.gaierror, UnicodeError) as e:
        raise OptionError("--host", f"{host!r} is not a host name or address this machine "
                                    f"can resolve ({getattr(e, 'strerror', None) or e})") from None
    with socket.socket(family, kind, proto) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as a server binds
        try:
            s.bind(address)
        except OSError as e:
            raise bind_error(host, port, e) from None
