"""The base type of every error a user can fix, and the checks of command-line options.

Every domain error (:class:`cadon_viz.data.DatasetError`,
:class:`cadon_viz.model.checkpoint.CheckpointError`, ...) derives from :class:`UserError`.
The command-line entry points print any of them as one line, ``ERROR <file or option>:
<reason>``, and exit with status 1; no Python traceback reaches the user
(see docs/errors.md).

This module imports nothing from the rest of the package, so every layer can use it.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


class UserError(Exception):
    """Bad input the user can fix: a file, a folder or an option; the message names it."""


class OptionError(UserError, ValueError):
    """A command-line option (or configuration field) out of its range.

    Args:
        option: The option as typed, e.g. ``--iterations``.
        reason: What is wrong with its value.
    """

    def __init__(self, option: str, reason: str):
        self.option = option
        self.reason = reason
        super().__init__(f"{option}: {reason}")

    def __reduce__(self):  # picklable, e.g. back from a worker process
        return (type(self), (self.option, self.reason))


class OutputError(UserError):
    """An output file or folder that cannot be written; the message names it."""


def os_error_message(error: OSError) -> str:
    """``<file>: <reason>`` for an operating-system error (permission, disk full, ...)."""
    where = error.filename if error.filename is not None else "<unknown file>"
    reason = error.strerror or str(error)
    return f"{where}: {reason[0].lower() + reason[1:] if reason else 'error'}"


def at_least(option: str, value: int | float, minimum: int | float) -> None:
    """Raises :class:`OptionError` unless ``value >= minimum``."""
    if value < minimum:
        raise OptionError(option, f"must be at least {minimum}, got {value}")


def writable_dir(path: Path | str, option: str = "--out") -> Path:
    """Creates ``path`` (and its parents) if needed and checks a file can be written there.

    Called before a command computes anything, so a read-only or misnamed output
    folder fails at once, not after minutes of work.

    Args:
        path: The output folder.
        option: The option that named it, for the message ("" for none).

    Returns:
        ``path`` as a :class:`Path`.

    Raises:
        OutputError: naming the option and the folder when it is a file, cannot be
            created, or does not take a new file.
    """
    path = Path(path)
    where = f"{option} {path}".strip()
    if path.exists() and not path.is_dir():
        raise OutputError(f"{where}: is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(f"{where}: cannot create the folder ({os_error_message(e)})") from None
    _probe(path, where)
    return path


def writable_file(path: Path | str, option: str = "--out") -> Path:
    """Checks that the file ``path`` can be written (its folder is created if needed).

    Raises:
        OutputError: when ``path`` is a folder or its folder does not take a new file.
    """
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{option} {path}".strip() + ": is a folder, not a file")
    writable_dir(path.parent, option)
    return path


def _probe(folder: Path, where: str) -> None:
    """Creates and removes a temporary file in ``folder``: a real write, which also
    finds what ``os.access`` does not (a read-only mount, a full quota)."""
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=".cadon-write-test-")
    except OSError as e:
        raise OutputError(f"{where}: cannot write there ({e.strerror or e})") from None
    os.close(fd)
    os.unlink(name)
