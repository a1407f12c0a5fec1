"""Schemas, export (validated), import round trips and progress of the labelling tool."""

import json

import pytest
import yaml

from cadon_viz.data import Dataset, DatasetError, ObjectInfo, SceneMeta, layout
from cadon_viz.data.files import atomic_write_yaml
from cadon_viz.data.keypoints import load_keypoints, save_keypoints
from cadon_viz.label.export import export_keypoints
from cadon_viz.label.importing import edits_from_don_yaml, edits_from_keypoints
from cadon_viz.label.progress import progress
from cadon_viz.label.schema import load_schema
from cadon_viz.label.store import Label, LabelKey, LabelStore
from cadon_viz.testing import write_sphere_scene

SCHEMA = {
    "name": "test",
    "categories": [
        {"name": "sphere", "keypoints": ["north", "south"], "skeleton": [["north", "south"]]},
        {"name": "box", "keypoints": ["corner"]},
    ],
}


@pytest.fixture
def setup(tmp_path):
    root = tmp_path / "ds"
    write_sphere_scene(root / "seq_0", n_frames=2)
    clutter = write_sphere_scene(root / "clutter_0", n_frames=2)
    meta = SceneMeta("multi_object", (ObjectInfo(1, "sphere_0", "sphere"),
                                      ObjectInfo(2, "box_0", "box"),
                                      ObjectInfo(3, "duck", None, distractor=True)))
    atomic_write_yaml(layout.scene_meta_path(clutter), meta.to_dict())
    schema_path = tmp_path / "schema.yaml"
    schema_path.write_text(yaml.safe_dump(SCHEMA))
    return Dataset.open(root), load_schema(schema_path), LabelStore(tmp_path / "labels")


def test_schema_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    for content, words in [
        ({"categories": [{"name": "a", "keypoints": []}]}, "non-empty keypoints"),
        ({"categories": [{"name": "a", "keypoints": ["x", "x"]}]}, "repeats"),
        ({"categories": [{"name": "a", "keypoints": ["x"], "skeleton": [["x", "y"]]}]},
         "skeleton"),
        ({"cats": []}, "'categories' list"),
    ]:
        bad.write_text(yaml.safe_dump(content))
        with pytest.raises(DatasetError, match=words) as info:
            load_schema(bad)
        assert str(bad) in str(info.value)


def test_export_validates_and_import_round_trips(setup, tmp_path):
    dataset, schema, store = setup
    store.apply(LabelKey("clutter_0", 1, 1, "north"), Label("sphere", 40.0, 10.0), "a")
    store.apply(LabelKey("clutter_0", 1, 2, "corner"), Label("box", 3.0, 4.0, 1), "a")
    store.apply(LabelKey("seq_0", 0, 1, "south"), Label("sphere", 40.0, 50.0), "a")
    content = export_keypoints(store.labels(), dataset, schema)
    out = tmp_path / "keypoints.json"
    save_keypoints(out, content)
    loaded = load_keypoints(out)
    assert len(loaded.images) == 2 and len(loaded.instances) == 3 and len(loaded.keypoints) == 3
    clutter = next(i for i in loaded.images if i.scene == "clutter_0")
    assert clutter.kind == "multi_object" and (clutter.width, clutter.height) == (80, 60)
    assert (dataset.root / clutter.file).is_file()
    box = next(i for i in loaded.instances if i.object == "box_0")
    assert box.object_id == 2

    fresh = LabelStore(tmp_path / "reimported")
    fresh.apply_many(edits_from_keypoints(out)[0])
    again = fresh.labels()
    original = store.labels()
    assert set(again) == set(original)
    for key, label in original.items():
        assert (again[key].u, again[key].v, again[key].visibility, again[key].category) == (
            label.u, label.v, label.visibility, label.category)


def test_export_refuses_labels_outside_the_image(setup, tmp_path):
    dataset, schema, store = setup
    store.apply(LabelKey("clutter_0", 0, 1, "north"), Label("sphere", 500.0, 10.0))
    with pytest.raises(DatasetError, match="outside the 80x60 image"):
        save_keypoints(tmp_path / "k.json", export_keypoints(store.labels(), dataset, schema))
    assert not (tmp_path / "k.json").exists()


def test_export_refuses_unknown_category(setup):
    dataset, schema, store = setup
    store.apply(LabelKey("clutter_0", 0, 1, "north"), Label("mug", 5.0, 5.0))
    with pytest.raises(DatasetError, match="'mug'"):
        export_keypoints(store.labels(), dataset, schema)


def test_don_yaml_import(setup, tmp_path):
    _, schema, store = setup
    don = [{"image_a": {"scene_name": "seq_0", "image_idx": 0, "pixels": [{"u": 1, "v": 2}]},
            "image_b": {"scene_name": "seq_0", "image_idx": 1,
                        "pixels": [{"u": 3, "v": 4}, {"u": 5, "v": 6}]}}]
    path = tmp_path / "don.yaml"
    path.write_text(yaml.safe_dump(don))
    store.apply_many(edits_from_don_yaml(path, schema, "sphere"))
    labels = store.labels()
    assert labels[LabelKey("seq_0", 1, 1, "south")].u == 5.0
    assert labels[LabelKey("seq_0", 0, 1, "north")].v == 2.0
    path.write_text(yaml.safe_dump([{"image_a": {"scene_name": "x"}}]))
    with pytest.raises(DatasetError, match="pair 0 image_a"):
        edits_from_don_yaml(path, schema, "sphere")
    path.write_text(json.dumps(don))
    with pytest.raises(DatasetError, match="'mug' is not in schema"):
        edits_from_don_yaml(path, schema, "mug")


def test_progress_counts_expected_keypoints(setup):
    dataset, schema, store = setup
    store.apply(LabelKey("clutter_0", 1, 1, "north"), Label("sphere", 4.0, 5.0))
    rows = progress(store, dataset, schema)
    assert [(r.scene, r.frame, r.labelled, r.expected) for r in rows] == [
        ("clutter_0", 0, 0, 3), ("clutter_0", 1, 1, 3)]


def test_label_cli_export_import_stats(setup, tmp_path, capsys):
    from cadon_viz.cli import label_main
    from cadon_viz.label.session import write_session

    dataset, _, store = setup
    write_session(store.folder, dataset.root, tmp_path / "schema.yaml")
    store.apply(LabelKey("clutter_0", 0, 1, "north"), Label("sphere", 4.0, 5.0))

    def run(*args):
        with pytest.raises(SystemExit) as e:
            label_main(list(args))
        return e.value.code

    out = store.folder / "keypoints.json"
    assert run("export", str(out)) == 0 and len(load_keypoints(out).keypoints) == 1
    assert run("export", str(tmp_path / "coco.json"), "--labels", str(store.folder),
               "--format", "coco") == 0
    assert json.loads((tmp_path / "coco.json").read_text())["annotations"][0]["keypoints"][:2] == [
        4.5, 5.5]
    assert run("import", str(out), "--labels", str(tmp_path / "again")) == 0
    assert LabelStore(tmp_path / "again").get(LabelKey("clutter_0", 0, 1, "north")).u == 4.0
    assert run("stats", str(store.folder)) == 0
    assert "overall: 1/6 keypoints, 0/2 images complete" in capsys.readouterr().out
    assert run("stats", str(tmp_path / "nowhere")) == 1
    assert "no dataset/schema recorded" in capsys.readouterr().out
