"""Labels survive a full disk and a torn line (issue [robust], items 1 and 2).

- A full disk: an append is whole or refused. The kernel may write only part of it (a
  short ``write``) and then refuse the rest (ENOSPC); the store then cuts the journal back
  to where it was and raises an error naming the journal, so nothing is acknowledged that
  is not on disk, and `cadon-label import` exits 1 having written none of its lines.
- A torn last line (a kill mid-write) is set aside on open, in ``journal.torn-<time>``
  next to the journal, with a message; the next append never glues onto it.
- A reader never sees half of an append in progress (it could be cut back).

The full-disk cases run on a 64 KiB tmpfs (root only; skipped with the reason elsewhere).
"""

from __future__ import annotations

import fcntl
import json
import os
import threading
from pathlib import Path

import pytest
from test_label_durability_support import fill, pad, small_disk

from cadon_viz.cli import label_main
from cadon_viz.data import Dataset, DatasetError
from cadon_viz.data.keypoints import load_keypoints
from cadon_viz.label.schema import load_schema
from cadon_viz.label.session import write_session
from cadon_viz.label.simulation import sim_labels
from cadon_viz.label.store import JOURNAL, Edit, Label, LabelKey, LabelStore

SCHEMA = Path(__file__).resolve().parents[1] / "labelling" / "schemas" / "shipped.yaml"
CAN = LabelKey("clutter_000", 1, 2, "lid_center")
TORN = b'{"key":{"scene":"clutter_000","frame":0,"obj'


def _run(*args) -> int:
    with pytest.raises(SystemExit) as e:
        label_main([str(a) for a in args])
    return e.value.code


def _error(capsys) -> str:
    out = capsys.readouterr()
    text = out.out + out.err
    assert "Traceback" not in text
    lines = [line for line in text.splitlines() if line.startswith("ERROR ")]
    assert len(lines) == 1, text
    return lines[0]


def _whole(path: Path) -> list[Edit]:
    """Every line of the journal, each of which must parse; the file ends in a newline."""
    data = path.read_bytes()
    assert data == b"" or data.endswith(b"\n"), f"{path} ends in a torn line: {data[-80:]!r}"
    return [Edit.from_json(line) for line in data.decode().splitlines()]


@pytest.fixture
def disk(tmp_path):
    with small_disk(tmp_path / "disk") as d:
        yield d


# ------------------------------------------------------------------ item 1: a full disk


def test_a_full_disk_refuses_the_append_whole_and_keeps_every_acknowledged_edit(disk):
    store = LabelStore(disk / "labels")
    pad(store.path, lambda i: store.apply(CAN, Label("can", float(i), 1.0), "pad"))
    filler = fill(disk)
    acknowledged = {}
    with pytest.raises((OSError, DatasetError)) as refused:
        for i in range(100):
            key = LabelKey("clutter_000", 0, 2, f"name_{i}")
            store.apply(key, Label("can", float(i), 2.0), "a")
            acknowledged[key] = float(i)  # apply returned: the page would say "Saved"
    _whole(store.path)
    fresh = LabelStore(store.folder).labels()
    for key, u in acknowledged.items():
        assert fresh.get(key) is not None and fresh[key].u == u, key
    assert str(store.path) in str(refused.value)
    assert "No space left on device" in str(refused.value)
    assert store.labels() == fresh  # the refused edit is not in memory either
    filler.unlink()  # space again: the store goes on
    later = LabelKey("clutter_000", 0, 2, "after")
    store.apply(later, Label("can", 5.0, 5.0), "a")
    assert set(LabelStore(store.folder).labels()) == set(acknowledged) | {CAN, later}
    _whole(store.path)


def _sim_keypoints(tiny_sim: Path, tmp_path: Path) -> tuple[Path, list[LabelKey]]:
    """A keypoints.json of every simulated keypoint of clutter_000 frame 0."""
    folder = tmp_path / "made"
    write_session(folder, tiny_sim, SCHEMA)
    sims = sim_labels(Dataset.open(tiny_sim).scene("clutter_000"), 0, load_schema(SCHEMA))
    LabelStore(folder).apply_many([Edit(k, v, "sim") for k, v in sims.items()])
    assert _run("export", folder / "keypoints.json") == 0
    return folder / "keypoints.json", sorted(sims)


def test_import_on_a_full_disk_exits_1_naming_the_journal_and_writes_none_of_it(
        disk, tiny_sim, tmp_path, capsys):
    source, keys = _sim_keypoints(tiny_sim, tmp_path)
    labels = disk / "labels"
    write_session(labels, tiny_sim, SCHEMA)
    store = LabelStore(labels)
    pad(store.path, lambda i: store.apply(CAN, Label("can", float(i), 1.0), "pad"))
    before = store.path.read_bytes()
    filler = fill(disk)
    capsys.readouterr()
    assert _run("import", source, "--labels", labels) == 1
    line = _error(capsys)
    assert f"ERROR {labels / JOURNAL}:" in line and "No space left on device" in line
    assert "imported" not in capsys.readouterr().out
    assert store.path.read_bytes() == before  # none of its lines
    filler.unlink()
    assert _run("import", source, "--labels", labels) == 0
    assert f"imported {len(keys)} keypoints" in capsys.readouterr().out
    assert _run("export", tmp_path / "k.json", "--labels", labels) == 0
    assert len(load_keypoints(tmp_path / "k.json").keypoints) == len(keys) + 1


def test_edits_that_would_not_replay_are_refused_whole(tmp_path):
    store = LabelStore(tmp_path)
    store.apply(CAN, Label("can", 1.0, 1.0))
    before = store.path.read_bytes()
    bad = [Edit(LabelKey("clutter_000", 0, 2, "a"), Label("can", 2.0, 2.0)),
           Edit(LabelKey("clutter_000", 0, 2, "b"), Label("can", float("nan"), 2.0))]
    with pytest.raises(DatasetError, match="nothing was written"):
        store.apply_many(bad)
    assert store.path.read_bytes() == before
    assert set(LabelStore(tmp_path).labels()) == {CAN}


# ------------------------------------------------------------------ item 2: a torn line


def test_a_torn_last_line_is_set_aside_on_open_with_a_message(tmp_path, capsys):
    LabelStore(tmp_path).apply(CAN, Label("can", 1.0, 1.0))
    whole = (tmp_path / JOURNAL).read_bytes()
    with open(tmp_path / JOURNAL, "ab") as f:
        f.write(TORN)  # what a kill mid-write leaves
    store = LabelStore(tmp_path)
    assert (tmp_path / JOURNAL).read_bytes() == whole
    aside = sorted(tmp_path.glob("journal.torn-*"))
    assert len(aside) == 1 and aside[0].read_bytes() == TORN
    message = capsys.readouterr().err
    assert str(tmp_path / JOURNAL) in message and aside[0].name in message
    key = LabelKey("clutter_000", 0, 2, "after")
    store.apply(key, Label("can", 2.0, 2.0))
    assert set(LabelStore(tmp_path).labels()) == {CAN, key}
    _whole(tmp_path / JOURNAL)


def test_a_line_torn_by_another_writer_is_never_glued_onto(tmp_path):
    store = LabelStore(tmp_path)
    store.apply(CAN, Label("can", 1.0, 1.0))
    with open(tmp_path / JOURNAL, "ab") as f:
        f.write(TORN)  # another process (an import) killed while this store is open
    key = LabelKey("clutter_000", 0, 2, "after")
    store.apply(key, Label("can", 2.0, 2.0))
    assert set(LabelStore(tmp_path).labels()) == {CAN, key}
    _whole(tmp_path / JOURNAL)
    assert [p.read_bytes() for p in tmp_path.glob("journal.torn-*")] == [TORN]


def test_export_stats_and_import_work_on_a_folder_with_a_torn_tail(tiny_sim, tmp_path, capsys):
    source, keys = _sim_keypoints(tiny_sim, tmp_path)
    labels = tmp_path / "labels"
    write_session(labels, tiny_sim, SCHEMA)
    LabelStore(labels).apply(CAN, Label("can", 20.0, 10.0, 2, "reviewer"), "t")
    with open(labels / JOURNAL, "ab") as f:
        f.write(TORN)
    assert _run("import", source, "--labels", labels) == 0
    assert "journal.torn-" in capsys.readouterr().err  # said, not silently dropped
    assert _run("export", labels / "keypoints.json") == 0
    assert len(load_keypoints(labels / "keypoints.json").keypoints) == len(keys) + 1
    assert _run("stats", labels) == 0
    assert len(list(labels.glob("journal.torn-*"))) == 1


def test_a_reader_waits_for_an_append_in_progress(tmp_path):
    store = LabelStore(tmp_path)
    store.apply(CAN, Label("can", 1.0, 1.0))
    size = store.path.stat().st_size
    line = Edit(LabelKey("clutter_000", 0, 2, "phantom"), Label("can", 3.0, 3.0)).to_json()
    fd = os.open(store.path, os.O_WRONLY | os.O_APPEND)
    seen: dict = {}
    reader = threading.Thread(target=lambda: seen.update(labels=store.labels()), daemon=True)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # a writer half way through a two-line append
        os.write(fd, (line + "\n" + line[:20]).encode())
        reader.start()
        reader.join(0.5)
        assert reader.is_alive(), "read half of an append that is still being written"
        os.ftruncate(fd, size)  # the writer's disk filled up: it cuts the append back
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
    reader.join(10)
    assert set(seen["labels"]) == {CAN}
    key = LabelKey("clutter_000", 0, 2, "after")
    store.apply(key, Label("can", 2.0, 2.0))
    assert set(store.labels()) == set(LabelStore(tmp_path).labels()) == {CAN, key}
    assert json.loads(store.path.read_text().splitlines()[-1])["key"]["name"] == "after"
