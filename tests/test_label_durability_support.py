"""A small disk to fill, for the durability tests of the label journal (this module holds
no tests): a tmpfs mounted for one test, a filler file that takes its last free page, and
journal padding that leaves the journal's last page almost full, so that the next append
is cut short by the kernel (a short ``write``) rather than refused whole."""

from __future__ import annotations

import errno
import subprocess
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

PAGE = 4096  # tmpfs allocates whole pages


@contextmanager
def small_disk(folder: Path, size: str = "64k") -> Iterator[Path]:
    """Mounts a tmpfs of ``size`` on ``folder`` for the block; skips the test where
    mounting is not allowed (not root, or no mount in this container)."""
    folder.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                          capture_output=True, text=True)
    if done.returncode:
        pytest.skip(f"needs `mount -t tmpfs` (root in a container that allows it): "
                    f"{(done.stderr or done.stdout).strip() or done.returncode}")
    try:
        yield folder
    finally:
        if subprocess.run(["umount", str(folder)], capture_output=True).returncode:
            subprocess.run(["umount", "-l", str(folder)], capture_output=True)


def fill(disk: Path) -> Path:
    """Writes ``disk/filler`` until the disk is full; delete the file to free the disk."""
    filler = disk / "filler"
    with open(filler, "wb", buffering=0) as f:
        for _ in range(100_000):  # bounded: 400 MB at most
            try:
                f.write(b"\0" * PAGE)
            except OSError as e:
                if e.errno != errno.ENOSPC:
                    raise
                break
    return filler


def slack(path: Path) -> int:
    """Bytes still free in the last page of ``path`` (writable on a full tmpfs)."""
    return -path.stat().st_size % PAGE


def pad(path: Path, append: Callable[[int], None], most: int = 1000) -> None:
    """Calls ``append(i)`` (one journal line each) until the last page of ``path`` has
    between 1 and ``most`` bytes free: an append longer than that is then cut short."""
    for i in range(200):
        if path.exists() and 0 < slack(path) <= most:
            return
        append(i)
    raise RuntimeError(f"could not pad {path} to a nearly full page")
