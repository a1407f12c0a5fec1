"""The durable file writes the label journal is built on: every byte of a write or an
error, a refused append cut back, and a side file written whole (POSIX file descriptors,
each write fsynced before it returns)."""

from __future__ import annotations

import errno
import os
import time
from pathlib import Path


def write_all(fd: int, payload: bytes) -> None:
    """Writes every byte of ``payload``: ``os.write`` may write fewer (a nearly full disk).

    Raises:
        OSError: when the rest cannot be written (ENOSPC, EIO...).
    """
    view = memoryview(payload)
    while view:
        written = os.write(fd, view)
        if written <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        view = view[written:]


def cut_back(fd: int, size: int) -> bool:
    """Truncates the journal back to ``size`` bytes (before a refused append); False if
    even that failed (the torn rest is then set aside by the next open or append)."""
    try:
        os.ftruncate(fd, size)
        os.fsync(fd)
    except OSError:
        return False
    return True


def utc_stamp() -> str:
    """The UTC time now, for side file names (``20261215T101500.123456Z``)."""
    now = time.time()
    return time.strftime("%Y%m%dT%H%M%S", time.gmtime(now)) + f".{int(now % 1 * 1e6):06d}Z"


def write_new(folder: Path, name: str, data: bytes) -> Path:
    """Writes ``data`` durably to a new file ``folder/name`` (``name-1``... if taken).

    Raises:
        OSError: if it cannot be written; a partly written file is removed.
    """
    for n in range(1000):
        path = folder / (name if n == 0 else f"{name}-{n}")
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            continue
        try:
            write_all(fd, data)
            os.fsync(fd)
        except OSError:
            os.close(fd)
            path.unlink(missing_ok=True)
            raise
        os.close(fd)
        return path
    raise OSError(errno.EEXIST, f"{folder / name}: 1000 side files of that name exist")
