"""The label store: an append-only journal of keypoint edits that never loses a save.

Every edit is one JSON line appended to ``journal.jsonl`` under an exclusive
file lock, flushed and fsynced before :meth:`LabelStore.apply` returns; only
then is the browser told "saved". The current labels are the replay of the
journal, so killing the server at any moment loses nothing that was reported
saved. Several browsers share one store: edits are serialised by a lock, and
undo is an ordinary appended edit that restores what the undoing client
overwrote.

An append is whole or refused: a write the kernel cuts short is continued, and
one it refuses (a full disk) is cut back to where the journal ended before, so
that :class:`JournalError` (naming the journal) is raised with nothing of the
append left behind. Readers take a shared lock, so they never see half of an
append that may still be cut back. A torn last line (a kill mid-write) is set
aside in ``journal.torn-<time>`` next to the journal, with a message, when the
store opens and before every append; it is never glued onto nor silently lost.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import sys
import threading
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from cadon_viz.data.errors import DatasetError
from cadon_viz.data.keypoints import now_iso
from cadon_viz.label.durable_files import cut_back, utc_stamp, write_all, write_new

JOURNAL = "journal.jsonl"
TORN = "journal.torn-"  # + UTC time: a torn last line, set aside


class JournalError(DatasetError):
    """An append to the journal was refused; nothing of it is in the journal."""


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
        self._recover()

    # ------------------------------------------------------------------ reading

    def _recover(self) -> None:
        """Replays the journal, setting aside a torn last line (see :meth:`_set_aside`).

        A journal this process may not write (a read-only folder) is only read; its torn
        line, if any, is then ignored with a warning.
        """
        if not self.path.exists():
            return
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_APPEND)
        except OSError:
            tail = self._replay()
            if tail:
                _warn(f"WARNING {self.path}: the last line is torn ({len(tail)} bytes, a "
                      "write cut off); it is ignored (the folder cannot be written)")
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            tail = self._replay_fd(fd)
            if tail:
                try:
                    self._set_aside(fd, tail)
                except OSError as e:
                    _warn(f"WARNING {self.path}: the last line is torn ({len(tail)} bytes); "
                          f"it is ignored, it could not be set aside ({_why(e)})")
        finally:
            os.close(fd)  # releases the lock

    def _replay(self) -> bytes:
        """Applies journal lines written since the last replay (by us or another process),
        under a shared lock; returns the torn tail after the last newline, if any."""
        try:
            fd = os.open(self.path, os.O_RDONLY)
        except FileNotFoundError:
            return b""
        try:
            fcntl.flock(fd, fcntl.LOCK_SH)  # an append in progress may still be cut back
            return self._replay_fd(fd)
        finally:
            os.close(fd)

    def _replay_fd(self, fd: int) -> bytes:
        """:meth:`_replay` from ``fd``, whose lock the caller holds."""
        size = os.fstat(fd).st_size
        if size < self._offset:  # cut below what was read: read it all again
            self._labels.clear()
            self._offset = self._lines = 0
        data = os.pread(fd, size - self._offset, self._offset)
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
        return tail

    def _set_aside(self, fd: int, tail: bytes) -> Path:
        """Moves a torn last line (``tail``, after the last newline) into a side file next
        to the journal, then cuts it off the journal; the caller holds the exclusive lock.

        Raises:
            OSError: if the side file cannot be written (the journal is then unchanged).
        """
        side = write_new(self.folder, TORN + utc_stamp(), tail)
        os.ftruncate(fd, self._offset)
        os.fsync(fd)
        _warn(f"WARNING {self.path}: its last line was torn (a write cut off, e.g. by a "
              f"kill): set aside {len(tail)} bytes in {side.name} next to it; the journal "
              "goes on from its last whole line")
        return side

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
        """Appends ``edits`` durably, whole or not at all.

        Raises:
            JournalError: naming the journal, when any of it could not be written (a full
                disk, an I/O error) or an edit would not replay; the journal is as before.
            DatasetError: if the journal holds a corrupt line.
        """
        payload = _encode(edits, self.path)
        what = f"{len(edits)} edit{'s' if len(edits) != 1 else ''}"
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_APPEND | os.O_CREAT, 0o644)
        except OSError as e:
            raise JournalError(self.path, f"cannot save {what}: cannot open it "
                                          f"({_why(e)})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            tail = self._replay_fd(fd)  # another process may have appended meanwhile
            if tail:
                try:
                    self._set_aside(fd, tail)
                except OSError as e:
                    raise JournalError(self.path, f"cannot save {what}: it ends in a torn "
                                                  "line that cannot be set aside "
                                                  f"({_why(e)}); nothing was written") from None
            start = os.fstat(fd).st_size
            try:
                write_all(fd, payload)
                os.fsync(fd)
            except OSError as e:
                raise JournalError(self.path, _refused(what, e, cut_back(fd, start))) from None
            self._replay_fd(fd)
        finally:
            os.close(fd)  # releases the lock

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


# ---------------------------------------------------------------------- helpers


def _encode(edits: list[Edit], path: Path) -> bytes:
    """The journal lines of ``edits``, each checked to replay as written.

    Raises:
        JournalError: naming the first edit that would make a corrupt line.
    """
    lines = []
    for i, edit in enumerate(edits):
        line = edit.to_json()
        try:
            Edit.from_json(line)
        except ValueError as e:
            raise JournalError(path, f"edit {i} of {len(edits)} ({edit.key}) cannot be "
                                     f"journalled: {e}; nothing was written") from None
        lines.append(line + "\n")
    return "".join(lines).encode("utf-8")


def _refused(what: str, error: OSError, was_cut_back: bool) -> str:
    """Why an append was refused, and in what state it left the journal."""
    state = ("nothing of it was written, the journal is as before" if was_cut_back else
             "the journal could not be cut back: its torn last line is set aside when it "
             "is next opened")
    return f"cannot save {what} ({_why(error)}); {state}. Free some space and save again"


def _why(error: OSError) -> str:
    return error.strerror or str(error)


def _warn(message: str) -> None:
    """Tells the user (stderr: the server's log, the command's terminal)."""
    print(message, file=sys.stderr, flush=True)
