"""What a user of `cadon-label` may get wrong, each answered by one `ERROR <file>: <reason>`
line and exit 1, with nothing saved lost or half-written:

- import of a keypoint outside the image, at NaN or infinity, or on an unknown scene or
  frame (refused before anything reaches the journal);
- export or import to a read-only folder; export to a folder path;
- a journal line whose frame or position has the wrong type, or one that is corrupt
  (named by its real line and byte offset);
- serve on a port that is in use, out of range, or a host this machine does not have.

And: export records the dataset in keypoints.json, so `cadon-viz eval correspondence`
runs on it without --dataset.
"""

import json
import os
import socket
import subprocess
from pathlib import Path

import pytest
import yaml

from cadon_viz.cli import label_main, main
from cadon_viz.data import DatasetError
from cadon_viz.label.session import write_session
from cadon_viz.label.store import JOURNAL, Label, LabelKey, LabelStore

SCHEMA = Path(__file__).resolve().parents[1] / "labelling" / "schemas" / "shipped.yaml"
CAN = LabelKey("clutter_000", 0, 2, "lid_center")


def _run(*args, entry=label_main) -> int:
    with pytest.raises(SystemExit) as e:
        entry([str(a) for a in args])
    return e.value.code


def _error(capsys) -> str:
    out = capsys.readouterr()
    text = out.out + out.err
    assert "Traceback" not in text
    lines = [line for line in text.splitlines() if line.startswith("ERROR ")]
    assert len(lines) == 1, text
    return lines[0]


@pytest.fixture
def labels(tiny_sim, tmp_path):
    folder = tmp_path / "labels"
    write_session(folder, tiny_sim, SCHEMA)
    LabelStore(folder).apply(CAN, Label("can", 20.0, 10.0, 2, "reviewer"), "t")
    return folder


def _don_yaml(path: Path, u) -> Path:
    path.write_text(yaml.safe_dump([{
        "image_a": {"scene_name": "seq_000_can_01", "image_idx": 0,
                    "pixels": [{"u": 3.0, "v": 4.0}]},
        "image_b": {"scene_name": "seq_000_can_01", "image_idx": 1,
                    "pixels": [{"u": u, "v": 4.0}]}}]))
    return path


@pytest.mark.parametrize("u", [5000.0, float("nan"), float("inf")])
def test_import_refuses_positions_outside_the_image_or_not_finite(labels, tmp_path, u, capsys):
    before = (labels / JOURNAL).read_bytes()
    source = _don_yaml(tmp_path / "don.yaml", u)
    assert _run("import", source, "--labels", labels, "--category", "can") == 1
    line = _error(capsys)
    assert str(source) in line and "nothing was" in line
    assert ("outside the 64x48 image" if u == 5000.0 else "not finite") in line
    assert (labels / JOURNAL).read_bytes() == before
    assert _run("export", labels / "keypoints.json") == 0  # export still works


def _keypoints_json(path: Path, scene: str, frame: int, dataset: Path) -> Path:
    path.write_text(json.dumps({
        "schema_version": 1, "dataset": str(dataset),
        "categories": [{"id": 1, "name": "can", "keypoints": ["lid_center"]}],
        "images": [{"id": 1, "scene": scene, "frame": frame, "file": "x.png", "width": 64,
                    "height": 48, "kind": "multi_object"}],
        "instances": [{"id": 1, "image": 1, "category": 1, "object_id": 2}],
        "keypoints": [{"instance": 1, "name": "lid_center", "u": 3.0, "v": 4.0,
                       "visibility": 2}],
        "provenance": {"annotator": "reviewer", "time": "2026-12-15T00:00:00Z", "tool": "t"}}))
    return path


@pytest.mark.parametrize("scene,frame,words", [("clutter_999", 0, "no scene 'clutter_999'"),
                                               ("clutter_000", 99, "has no frame 99")])
def test_import_refuses_unknown_scenes_and_frames(labels, tiny_sim, tmp_path, scene, frame,
                                                  words, capsys):
    source = _keypoints_json(tmp_path / "k.json", scene, frame, tiny_sim)
    fresh = tmp_path / "fresh"
    assert _run("import", source, "--labels", fresh) == 1  # checked against k.json's dataset
    assert words in _error(capsys)
    assert not (fresh / JOURNAL).exists()
    before = (labels / JOURNAL).read_bytes()
    assert _run("import", source, "--labels", labels) == 1  # against the session's
    assert words in _error(capsys)
    assert (labels / JOURNAL).read_bytes() == before


@pytest.fixture
def read_only(tmp_path):
    """Makes folders read-only for this user, root included (`chattr +i` there)."""
    made = []

    def make(folder: Path) -> Path:
        folder.mkdir(parents=True, exist_ok=True)
        if os.geteuid() == 0:
            if subprocess.run(["chattr", "+i", str(folder)], capture_output=True).returncode:
                pytest.skip("running as root where chattr +i is not allowed")
        else:
            folder.chmod(0o555)
        made.append(folder)
        try:
            (folder / ".probe").write_text("x")
        except OSError:
            return folder
        pytest.skip("cannot make a read-only folder here")

    yield make
    for folder in made:
        if os.geteuid() == 0:
            subprocess.run(["chattr", "-i", str(folder)], check=False)
        else:
            folder.chmod(0o755)


def test_export_and_import_to_a_read_only_folder(labels, tmp_path, read_only, capsys):
    locked = read_only(tmp_path / "locked")
    assert _run("export", locked / "keypoints.json", "--labels", labels) == 1
    assert str(locked) in _error(capsys)
    read_only(labels)
    before = (labels / JOURNAL).read_bytes()
    assert _run("export", tmp_path / "k.json", "--labels", labels) == 0  # reading is fine
    assert _run("import", tmp_path / "k.json", "--labels", labels) == 1
    assert str(labels) in _error(capsys)
    assert (labels / JOURNAL).read_bytes() == before


def test_export_to_a_folder_path(labels, tmp_path, capsys):
    (tmp_path / "out").mkdir()
    assert _run("export", tmp_path / "out", "--labels", labels) == 1
    line = _error(capsys)
    assert "is a folder" in line and str(tmp_path / "out") in line


@pytest.mark.parametrize("field,value,words", [("frame", "x", "'frame' must be an integer"),
                                               ("u", "abc", "'u' must be a finite number")])
def test_a_journal_line_of_the_wrong_type_names_the_line(labels, field, value, words, capsys):
    line = {"key": {"scene": "clutter_000", "frame": 0, "object_id": 2, "name": "rim"},
            "label": {"category": "can", "u": 1.0, "v": 2.0}, "client": "x"}
    (line["key"] if field in line["key"] else line["label"])[field] = value
    with open(labels / JOURNAL, "a") as f:
        f.write(json.dumps(line) + "\n")
    assert _run("export", labels / "keypoints.json") == 1
    error = _error(capsys)
    assert str(labels / JOURNAL) in error and "journal line 2 " in error and words in error
    assert "keypoints.json" not in error.split(":")[0]


def test_a_corrupt_line_is_reported_at_its_real_line_and_offset(tmp_path):
    store = LabelStore(tmp_path)
    for i in range(3):
        store.apply(LabelKey("s", i, 1, "p"), Label("can", 1.0, 1.0))
    size = (tmp_path / JOURNAL).stat().st_size
    with open(tmp_path / JOURNAL, "a") as f:
        f.write("{garbage\n")
    with pytest.raises(DatasetError, match=f"journal line 4 \\(byte offset {size}\\)"):
        store.labels()  # a replay that starts after the three good lines


def test_export_records_the_dataset_so_eval_needs_no_dataset_option(tiny_sim, tmp_path):
    from cadon_viz.data import Dataset
    from cadon_viz.label.schema import load_schema
    from cadon_viz.label.simulation import sim_labels

    folder = tmp_path / "labels"
    write_session(folder, tiny_sim, SCHEMA)
    ds, schema = Dataset.open(tiny_sim), load_schema(SCHEMA)
    store = LabelStore(folder)
    for scene in ("seq_000_can_01", "clutter_000"):
        sims = sim_labels(ds.scene(scene), 0, schema)
        store.apply_many([_edit(k, v) for k, v in sims.items()])
    out = tmp_path / "elsewhere" / "keypoints.json"
    assert _run("export", out, "--labels", folder) == 0
    assert json.loads(out.read_text())["dataset"] == os.path.relpath(tiny_sim, out.parent)
    assert _run("eval", "correspondence", "--benchmark", out, "--daisy", "--out",
                tmp_path / "eval", entry=main) == 0
    metrics = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    assert metrics["multi_object"]["DAISY"]["pairs"] > 0


def _edit(key, label):
    from cadon_viz.label.store import Edit

    return Edit(key, label, "test")


@pytest.mark.parametrize("host,port,words", [("127.0.0.1", None, "already in use"),
                                             ("127.0.0.1", 70000, "is not a TCP port"),
                                             ("10.255.255.1", 8123, "not an address")])
def test_serve_refuses_a_port_in_use_or_out_of_range_and_a_foreign_host(
        tiny_sim, tmp_path, host, port, words, capsys):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = port or busy.getsockname()[1]
        assert _run("serve", tiny_sim, "--schema", SCHEMA, "--out", tmp_path / "o",
                    "--host", host, "--port", port) == 1
    line = _error(capsys)
    assert words in line and ("--port" in line or "--host" in line)
