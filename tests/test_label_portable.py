"""Portable labelled sets: session.yaml names its dataset by a relative path, the
generator recipe and a fingerprint, so that a labelling folder works after a move or a
fresh clone, says how to recreate a missing dataset, and refuses another dataset."""

import json
import shutil

import pytest
import yaml

from cadon_viz.cli import label_main
from cadon_viz.data import Dataset, DatasetError, layout
from cadon_viz.data.files import atomic_write_yaml, read_yaml
from cadon_viz.data.keypoints import load_keypoints
from cadon_viz.label.fingerprint import fingerprint
from cadon_viz.label.recipe import recipe_of
from cadon_viz.label.session import SESSION, open_dataset, read_session, write_session
from cadon_viz.label.store import Label, LabelKey, LabelStore

SCHEMA = "labelling/schemas/shipped.yaml"
KEY = LabelKey("clutter_000", 0, 2, "lid_center")


def _run(*args) -> int:
    with pytest.raises(SystemExit) as e:
        label_main([str(a) for a in args])
    return e.value.code


@pytest.fixture
def project(tiny_sim, tmp_path):
    """A repository-like tree: data/tiny (a copy of the tiny preset), labelling/set."""
    from pathlib import Path

    root = tmp_path / "repo"
    data = root / "data" / "tiny"
    shutil.copytree(tiny_sim, data)
    schema = root / "labelling" / "schemas" / "shipped.yaml"
    schema.parent.mkdir(parents=True)
    shutil.copy(Path(__file__).resolve().parents[1] / SCHEMA, schema)
    folder = root / "labelling" / "set"
    write_session(folder, data, schema)
    LabelStore(folder).apply(KEY, Label("can", 20.0, 10.0, 2, "reviewer"), "t")
    return root, data, folder


def test_session_records_relative_paths_recipe_and_fingerprint(project):
    root, data, folder = project
    saved = yaml.safe_load((folder / SESSION).read_text())
    assert saved["dataset"]["path"] == "../../data/tiny"
    assert saved["schema"] == "../schemas/shipped.yaml"
    assert saved["dataset"]["generator"] == {"preset": "tiny", "seed": 0, "width": 64,
                                             "height": 48}
    assert saved["dataset"]["fingerprint"] == fingerprint(Dataset.open(data))


def test_a_moved_tree_still_exports_with_a_relative_dataset_field(project, tmp_path):
    root, _, _ = project
    moved = tmp_path / "elsewhere" / "clone"
    shutil.move(root, moved)
    out = moved / "labelling" / "set" / "keypoints.json"
    assert _run("export", out) == 0
    raw = json.loads(out.read_text())
    assert raw["dataset"] == "../../data/tiny"
    assert len(load_keypoints(out).keypoints) == 1


def test_a_dataset_moved_alone_is_accepted_by_its_fingerprint(project, tmp_path):
    _, data, folder = project
    shutil.move(data, tmp_path / "moved-data")
    assert _run("export", folder / "k.json", "--dataset", tmp_path / "moved-data") == 0
    assert (folder / "k.json").is_file()


def test_a_missing_dataset_names_the_command_that_recreates_it(project, capsys):
    _, data, folder = project
    shutil.rmtree(data)
    assert _run("export", folder / "keypoints.json") == 1
    out = capsys.readouterr().out
    assert out.startswith("ERROR ") and "dataset folder does not exist" in out
    assert "cadon-viz generate --out" in out and "--preset tiny --seed 0 --width 64 " \
                                                  "--height 48" in out
    assert "/../" not in out  # the path as a user would type it
    assert "Traceback" not in out and not (folder / "keypoints.json").exists()


def test_regenerate_recreates_the_same_dataset(project, capsys):
    _, data, folder = project
    shutil.rmtree(data)
    assert _run("export", folder / "keypoints.json", "--regenerate") == 0
    assert "recreating the dataset: cadon-viz generate" in capsys.readouterr().out
    assert len(load_keypoints(folder / "keypoints.json").keypoints) == 1


def test_another_dataset_is_refused(project, capsys):
    """A copy generated with another seed (here: its recorded seed and one pose edited)
    is not labelled or exported against."""
    _, data, folder = project
    scene = data / "clutter_000"
    meta = read_yaml(layout.scene_meta_path(scene))
    meta["ground_truth"]["generator"]["seed"] = 7
    atomic_write_yaml(layout.scene_meta_path(scene), meta)
    assert recipe_of(Dataset.open(data)) is None  # the scenes disagree now
    for other in Dataset.open(data).scenes:
        m = read_yaml(layout.scene_meta_path(other.path))
        m["ground_truth"]["generator"]["seed"] = 7
        atomic_write_yaml(layout.scene_meta_path(other.path), m)
    assert _run("export", folder / "keypoints.json") == 1
    out = capsys.readouterr().out
    assert "is not the dataset" in out and "seed 7 (labelled: 0)" in out
    assert not (folder / "keypoints.json").exists()
    assert _run("serve", data, "--schema", SCHEMA, "--out", folder) == 1
    assert "is not the dataset" in capsys.readouterr().out
    assert _run("stats", folder) == 1


def test_a_changed_pose_is_refused(project):
    _, data, folder = project
    pose = layout.pose_data_path(data / "seq_000_can_00")
    if not pose.is_file():
        pose = layout.pose_data_path(Dataset.open(data).scenes[0].path)
    text = pose.read_text()
    changed = text.replace("0.", "0.1", 1)
    assert changed != text
    pose.write_text(changed)
    with pytest.raises(DatasetError, match="is not the dataset"):
        open_dataset(read_session(folder))


def test_a_first_format_session_is_still_read(project):
    root, data, folder = project
    (folder / SESSION).write_text(yaml.safe_dump(
        {"dataset": str(data), "schema": str(root / "labelling/schemas/shipped.yaml")}))
    session = read_session(folder)
    assert session.fingerprint is None and open_dataset(session).root == data
