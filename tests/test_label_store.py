"""The journal-backed label store: durability, replay, undo/redo, concurrent writers."""

import multiprocessing as mp

import pytest

from cadon_viz.data import DatasetError
from cadon_viz.label.store import JOURNAL, Label, LabelKey, LabelStore

K1 = LabelKey("clutter_0", 3, 2, "top_rim_front")
K2 = LabelKey("clutter_0", 3, 5, "spine_middle")


def test_set_move_delete_and_reload(tmp_path):
    store = LabelStore(tmp_path)
    store.apply(K1, Label("can", 10.0, 20.0), client="a")
    store.apply(K1, Label("can", 12.0, 21.0), client="a")  # move
    store.apply(K2, Label("book", 1.0, 2.0, visibility=1), client="a")
    store.apply(K2, None, client="a")  # delete
    reloaded = LabelStore(tmp_path).labels()
    assert set(reloaded) == {K1}
    assert (reloaded[K1].u, reloaded[K1].v) == (12.0, 21.0) and reloaded[K1].time


def test_torn_last_line_is_ignored(tmp_path):
    store = LabelStore(tmp_path)
    store.apply(K1, Label("can", 1.0, 1.0))
    with open(tmp_path / JOURNAL, "a") as f:
        f.write('{"key": {"scene": "clutter_0", "fra')  # killed mid-write
    assert set(LabelStore(tmp_path).labels()) == {K1}


def test_corrupt_middle_line_is_a_clear_error(tmp_path):
    (tmp_path / JOURNAL).write_text("not json\n")
    with pytest.raises(DatasetError, match="journal line 1 .byte offset 0. is corrupt"):
        LabelStore(tmp_path)


def test_undo_redo_per_client(tmp_path):
    store = LabelStore(tmp_path)
    store.apply(K1, Label("can", 1.0, 1.0), client="a")
    store.apply(K1, Label("can", 5.0, 5.0), client="a")
    assert store.undo("a") == K1 and store.get(K1).u == 1.0
    assert store.undo("a") == K1 and store.get(K1) is None
    assert store.undo("a") is None
    assert store.redo("a") == K1 and store.get(K1).u == 1.0
    assert store.redo("a") == K1 and store.get(K1).u == 5.0
    assert LabelStore(tmp_path).get(K1).u == 5.0  # undo and redo are journalled too


def test_undo_never_clobbers_another_clients_edit(tmp_path):
    store = LabelStore(tmp_path)
    store.apply(K1, Label("can", 1.0, 1.0), client="a")
    store.apply(K1, Label("can", 9.0, 9.0), client="b")
    assert store.undo("a") is None and store.get(K1).u == 9.0


def _writer(folder, worker, n):
    store = LabelStore(folder)
    for i in range(n):
        store.apply(LabelKey("s", i, worker, "p"), Label("c", float(i), 0.0), client=str(worker))


def test_two_processes_never_lose_each_others_labels(tmp_path):
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_writer, args=(tmp_path, w, 40)) for w in (1, 2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    labels = LabelStore(tmp_path).labels()
    assert len(labels) == 80


def test_a_second_store_sees_new_edits(tmp_path):
    a, b = LabelStore(tmp_path), LabelStore(tmp_path)
    a.apply(K1, Label("can", 3.0, 4.0))
    assert b.get(K1).u == 3.0
