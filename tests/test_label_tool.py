"""The labelling tool without a browser: pure helpers (click -> instance, nearest label,
next image, progress), simulation auto-labels, the drawing, and clear errors from
`cadon-label serve` / `import` on malformed schema, journal and keypoints.json files."""

import json

import numpy as np
import pytest
import yaml

from cadon_viz.cli import label_main
from cadon_viz.data import Dataset
from cadon_viz.label import draw
from cadon_viz.label.frame import (
    image_labels,
    instance_at,
    labelable_objects,
    nearest_label,
    next_name,
    snap,
)
from cadon_viz.label.progress import ImageProgress, progress_text, step_image
from cadon_viz.label.schema import load_schema
from cadon_viz.label.simulation import sim_labels
from cadon_viz.label.store import Label, LabelKey

SCHEMA = "labelling/schemas/shipped.yaml"


def _run(*args) -> int:
    with pytest.raises(SystemExit) as e:
        label_main(list(args))
    return e.value.code


def test_click_to_instance_and_snap():
    mask = np.zeros((4, 6), np.int32)
    mask[1:3, 2:5] = 7
    assert instance_at(mask, 3.0, 2.0) == 7
    assert instance_at(mask, 1.4, 1.0) == 0  # rounds to column 1: background
    assert instance_at(mask, 1.6, 1.0) == 7  # rounds to column 2
    assert instance_at(mask, -3.0, 1.0) == 0 and instance_at(mask, 10.0, 1.0) == 0
    assert snap(12.345, 6.71, 64, 48) == (12.3, 6.7)
    assert snap(-0.6, 3.0, 64, 48) is None and snap(63.6, 3.0, 64, 48) is None
    u, _ = snap(63.49, 3.0, 64, 48)
    assert -0.5 <= u < 63.5


def test_nearest_label_and_next_name():
    labels = {LabelKey("s", 0, 1, "a"): Label("can", 10.0, 10.0),
              LabelKey("s", 0, 2, "b"): Label("can", 14.0, 10.0),
              LabelKey("t", 0, 1, "a"): Label("can", 11.0, 10.0)}
    mine = image_labels(labels, ("s", 0))
    assert len(mine) == 2
    assert nearest_label(mine, 11.5, 10.0, 3.0) == LabelKey("s", 0, 1, "a")
    assert nearest_label(mine, 13.0, 10.5, 3.0) == LabelKey("s", 0, 2, "b")
    assert nearest_label(mine, 30.0, 10.0, 3.0) is None
    names = ("a", "b", "c", "d")
    assert next_name(names, {"a"}) == "b"
    assert next_name(names, {"a", "c"}, after="b") == "d"
    assert next_name(names, {"a", "d"}, after="c") == "b"  # wraps
    assert next_name(names, set(names), after="c") == "c"


def test_step_image_and_progress_text():
    rows = [ImageProgress("x", 0, 5, 5), ImageProgress("x", 1, 0, 5),
            ImageProgress("y", 0, 5, 5), ImageProgress("y", 1, 2, 5)]
    assert step_image(rows, ("x", 0), 1) == ("x", 1)
    assert step_image(rows, ("x", 1), 1, todo_only=True) == ("y", 1)
    assert step_image(rows, ("y", 1), -1, todo_only=True) == ("x", 1)
    assert step_image(rows, ("y", 1), 1) is None
    assert step_image(rows, ("x", 0), -1) is None
    text = progress_text(rows, ("y", 1))
    assert text == "this image 2/5 · overall 12/20 keypoints, 2/4 images complete, 2 to do"


def test_simulation_labels_and_objects(tiny_sim):
    ds, schema = Dataset.open(tiny_sim), load_schema(SCHEMA)
    scene = ds.scene("clutter_000")
    frame = scene.frame(0)
    objects = labelable_objects(scene, schema, frame.instance_mask())
    assert [(o.instance_id, o.category) for o in objects] == [(1, "mug"), (2, "can")]
    sims = sim_labels(scene, 0, schema)
    assert {k.object_id for k in sims} == {1, 2}
    assert all(v.annotator == "simulation" and v.visibility in (1, 2) for v in sims.values())
    assert {k.name for k in sims if k.object_id == 2} <= set(schema.category("can").keypoints)
    picture = draw.render(frame.rgb(), sims, schema, instance_mask=frame.instance_mask(),
                          selected_object=2, selected=next(iter(sims)))
    assert picture.shape == (480, 640, 3) and picture.dtype == np.uint8
    assert draw.display_scale(160) == 4 and draw.display_scale(640) == 1
    assert draw.to_display(0.0, 0.0, 4) == (2, 2)  # centre of the enlarged first pixel


def test_serve_reports_malformed_schema(tiny_sim, tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"categories": [{"name": "can", "keypoints": ["a", "a"]}]}))
    assert _run("serve", str(tiny_sim), "--schema", str(bad), "--out", str(tmp_path / "o")) == 1
    out = capsys.readouterr().out
    assert "ERROR" in out and str(bad) in out and "repeats a keypoint name" in out
    assert _run("serve", str(tiny_sim), "--schema", str(tmp_path / "none.yaml"),
                "--out", str(tmp_path / "o")) == 1
    assert "none.yaml" in capsys.readouterr().out


def test_serve_and_stats_report_a_corrupt_journal(tiny_sim, tmp_path, capsys):
    folder = tmp_path / "labels"
    folder.mkdir()
    good = {"key": {"scene": "clutter_000", "frame": 0, "object_id": 2, "name": "lid_center"},
            "label": {"category": "can", "u": 1.0, "v": 2.0}, "client": "a"}
    (folder / "journal.jsonl").write_text(json.dumps(good) + "\n{not json}\n")
    assert _run("serve", str(tiny_sim), "--schema", SCHEMA, "--out", str(folder)) == 1
    out = capsys.readouterr().out
    assert "journal.jsonl" in out and "corrupt" in out and "line 2" in out
    assert _run("stats", str(folder), "--dataset", str(tiny_sim), "--schema", SCHEMA) == 1
    assert "corrupt" in capsys.readouterr().out


def test_import_reports_malformed_keypoints_json(tmp_path, capsys):
    bad = tmp_path / "keypoints.json"
    bad.write_text(json.dumps({"schema_version": 1, "categories": [
        {"id": 1, "name": "can", "keypoints": ["a"]}], "images": [], "instances": [
        {"id": 1, "image": 9, "category": 1, "object_id": 1}], "keypoints": []}))
    assert _run("import", str(bad), "--labels", str(tmp_path / "l")) == 1
    out = capsys.readouterr().out
    assert "ERROR" in out and "keypoints.json" in out and "unknown image 9" in out
    bad.write_text("{")
    assert _run("import", str(bad), "--labels", str(tmp_path / "l")) == 1
    assert "keypoints.json" in capsys.readouterr().out
