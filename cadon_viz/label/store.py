"""The label store: an append-only journal of keypoint edits that never loses a save.

Every edit is one JSON line appended to ``journal.jsonl`` under an exclusive
file lock, flushed and fsynced before :meth:`LabelStore.apply` returns; only
then is the browser told "saved". The current labels are the replay of the
journal, so killing the server at any moment loses nothing that was reported
saved (a torn last line, from a kill mid-write, is ignored on replay). Several
browsers share one store: edits are serialised by a lock, and undo is an
ordinary appended edit that restores what the undoing client overwrote.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import threading
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from cadon_viz.data.errors import DatasetError
from cadon_viz.eval.keypoints import now_iso

JOURNAL = "journal.jsonl"


@dataclass(frozen=True, order=True)
class LabelKey:
    """Which keypoint: an object instance in one frame of one scene, and the name."""

    scene: str
    frame: int
    object_id: int
    name: str


@dataclass(frozen=True)
class Label:
    """A placed keypoint.

    Attributes:
        category: Category of the object (fixes the schema the name belongs to).
        u: Column of the pixel centre convention (see docs/keypoints.md).
        v: Row.
        visibility: 1 = occluded, 2 = visible.
        annotator: Who placed it ("simulation" for imported auto-labels).
        time: ISO 8601 UTC time of the edit.
    """

    category: str
    u: float
    v: float
    visibility: int = 2
    annotator: str = "unknown"
    time: str = ""


@dataclass(frozen=True)
class Edit:
    """One journal line: set ``key`` to ``label``, or delete it when ``label`` is None."""

    key: LabelKey
    label: Label | None
    client: str = ""

    def to_json(self) -> str:
        return json.dumps(
            {"key": asdict(self.key), "label": asdict(self.label) if self.label else None,
             "client": self.client},
            separators=(",", ":"),
        )

    @staticmethod
    def from_json(line: str) -> Edit:
        """Parses one journal line.

        Raises:
            ValueError: naming the field that is missing or of the wrong type.
        """
        raw = json.loads(line)
        if not isinstance(raw, dict) or not isinstance(raw.get("key"), dict):
            raise ValueError("needs a 'key' mapping")
        k = raw["key"]
        key = LabelKey(_field(k, "scene", str), _field(k, "frame", int),
                       _field(k, "object_id", int), _field(k, "name", str))
        label = raw.get("label")
        if label is None:
            return Edit(key, None, str(raw.get("client", "")))
        if not isinstance(label, dict):
            raise ValueError("'label' must be a mapping or null")
        u, v = _field(label, "u", float), _field(label, "v", float)
        visibility = _field(label, "visibility", int, 2)
        if visibility not in (1, 2):
            raise ValueError(f"'visibility' must be 1 or 2, not {visibility}")
        return Edit(key, Label(_field(label, "category", str), u, v, visibility,
                               _field(label, "annotator", str, "unknown"),
                               _field(label, "time", str, "")), str(raw.get("client", "")))


_MISSING = object()


def _field(raw: dict, name: str, kind: type, default=_MISSING):
    """``raw[name]`` checked to be a ``kind`` (int: not bool; float: any finite number)."""
    if name not in raw:
        if default is _MISSING:
            raise ValueError(f"missing {name!r}")
        return default
    value = raw[name]
    if kind is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) \
            and math.isfinite(value)
        if not ok:
            raise ValueError(f"{name!r} must be a finite number, not {value!r}")
        return float(value)
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise ValueError(f"{name!r} must be {'an integer' if kind is int else 'a string'}, "
                         f"not {value!r}")
    return value


class LabelStore:
    """Labels of one labelling folder, shared by every browser client.

    Args:
        folder: Where the journal lives (created if missing).
    """

    def __init__(self, folder: Path | str):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.path = self.folder / JOURNAL
        self._lock = threading.Lock()
        self._labels: dict[LabelKey, Label] = {}
        self._undo: dict[str, list[tuple[LabelKey, Label | None, Label | None]]] = {}
        self._redo: dict[str, list[tuple[LabelKey, Label | None, Label | None]]] = {}
        self._offset = 0
        self._lines = 0  # complete lines replayed so far
        self._replay()

    # ------------------------------------------------------------------ reading

    def _replay(self) -> None:
        """Applies journal lines written since the last replay (by us or another process)."""
        if not self.path.exists():
            return
        with open(self.path, "rb") as f:
            f.seek(self._offset)
            data = f.read()
        lines = data.split(b"\n")
        complete, tail = lines[:-1], lines[-1]  # tail: empty, or a torn line from a kill
        offset = self._offset
        for number, raw in enumerate(complete, start=self._lines + 1):
            if raw.strip():
                try:
                    edit = Edit.from_json(raw.decode("utf-8"))
                except (ValueError, UnicodeDecodeError) as e:
                    raise DatasetError(self.path, f"journal line {number} (byte offset {offset}) "
                                                  f"is corrupt: {e}") from None
                self._set(edit.key, edit.label)
            offset += len(raw) + 1
        self._lines += len(complete)
        self._offset += len(data) - len(tail)

    def _set(self, key: LabelKey, label: Label | None) -> None:
        if label is None:
            self._labels.pop(key, None)
        else:
            self._labels[key] = label

    def labels(self) -> dict[LabelKey, Label]:
        """A snapshot of every current label."""
        with self._lock:
            self._replay()
            return dict(self._labels)

    def get(self, key: LabelKey) -> Label | None:
        with self._lock:
            self._replay()
            return self._labels.get(key)

    # ------------------------------------------------------------------ writing

    def _append(self, edits: list[Edit]) -> None:
        payload = "".join(e.to_json() + "\n" for e in edits).encode("utf-8")
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            try:
                self._replay()  # another process may have appended meanwhile
                os.write(fd, payload)
                os.fsync(fd)
            finally:
                fcntl.flock(fd, fcntl.LOCK_UN)
        finally:
            os.close(fd)
        self._replay()

    def apply(self, key: LabelKey, label: Label | None, client: str = "") -> None:
        """Sets (or, with ``label=None``, deletes) one label; durable when this returns."""
        if label is not None and not label.time:
            label = replace(label, time=now_iso())
        with self._lock:
            self._replay()
            before = self._labels.get(key)
            self._append([Edit(key, label, client)])
            self._undo.setdefault(client, []).append((key, before, label))
            self._redo.pop(client, None)

    def apply_many(self, edits: list[Edit]) -> None:
        """Appends many edits at once (imports); not recorded for undo."""
        with self._lock:
            self._append(edits)

    def undo(self, client: str = "") -> LabelKey | None:
        """Reverts this client's last edit; returns its key, or None if nothing to undo.

        An edit someone else has since overwritten is skipped, not clobbered.
        """
        return self._step(client, self._undo, self._redo, restore_before=True)

    def redo(self, client: str = "") -> LabelKey | None:
        """Re-applies this client's last undone edit."""
        return self._step(client, self._redo, self._undo, restore_before=False)

    def _step(self, client: str, source: dict, target: dict, restore_before: bool):
        with self._lock:
            self._replay()
            stack = source.get(client, [])
            while stack:
                key, before, after = stack.pop()
                expected, wanted = (after, before) if restore_before else (before, after)
                if self._labels.get(key) != expected:
                    continue  # changed by someone else since: leave it alone
                self._append([Edit(key, wanted, client)])
                target.setdefault(client, []).append((key, before, after))
                return key
            return None
