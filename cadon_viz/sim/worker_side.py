"""What runs inside a worker process of :mod:`cadon_viz.sim.workers`, beside its loop:
priority, the request stream, errors fit for the pipe, and a quiet end.

A worker leaves Ctrl+C to the render loop, which closes the workers in order, and ends
without a traceback when the render loop is gone (killed: its pipe end breaks).
"""

from __future__ import annotations

import contextlib
import os
import pickle
import signal
from collections.abc import Iterator


@contextlib.contextmanager
def quiet_end() -> Iterator[None]:
    """Wraps a worker's body: SIGINT ignored, a broken pipe to the render loop ends it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    except OSError:  # BrokenPipeError, ConnectionResetError: nobody is listening any more
        pass


def idle_priority() -> None:
    """Runs this process only on cores nothing else wants (Linux; where a sandbox
    refuses, it keeps its priority)."""
    if hasattr(os, "SCHED_IDLE"):
        try:
            os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
        except OSError:
            pass


def portable(exc: Exception) -> Exception:
    """``exc`` if it survives the trip through the pipe, else a RuntimeError that says it."""
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:  # noqa: BLE001 - any pickling failure
        return RuntimeError(f"{type(exc).__name__}: {exc}")
    return exc


def messages(conn):
    """A worker's requests, until the render loop sends None or goes away."""
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):  # the render loop closed its end or was killed
            return
        if message is None:
            return
        yield message
