"""Helpers for tests of generated datasets: a scene folder's digest, and the check that an
option adding scenes left every other scene byte for byte as it was."""

from __future__ import annotations

import hashlib
from pathlib import Path


def scene_digest(scene_dir: Path) -> str:
    """SHA-256 over every file of a scene folder (relative paths and contents)."""
    h = hashlib.sha256()
    for f in sorted(p for p in Path(scene_dir).rglob("*") if p.is_file()):
        h.update(f.relative_to(scene_dir).as_posix().encode() + f.read_bytes())
    return h.hexdigest()


def assert_others_unchanged(with_added, without, added_prefix: str) -> None:
    """Every scene of ``without`` is in ``with_added``, in order and byte for byte, and the
    scenes named ``added_prefix...`` are the only ones it adds."""
    assert [s.name for s in without] == [s.name for s in with_added
                                         if not s.name.startswith(added_prefix)]
    for scene in without:
        assert scene_digest(scene.path) == scene_digest(with_added.root / scene.name), scene.name
