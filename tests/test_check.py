"""`cadon-viz check` finds every class of bad input and names the file."""

import numpy as np
import pytest
import yaml

from cadon_viz.cli import main
from cadon_viz.data import layout
from cadon_viz.data.check import check_dataset
from cadon_viz.data.scene_files import write_depth, write_mask, write_png
from cadon_viz.testing import write_sphere_scene


@pytest.fixture
def scene(tmp_path):
    return write_sphere_scene(tmp_path / "ds" / "scene_0", n_frames=3)


def problems_of(scene_dir):
    return [(p.path, p.reason) for p in check_dataset(scene_dir.parent, progress=False)]


def assert_one(scene_dir, path, words):
    found = problems_of(scene_dir)
    assert any(p == path and words in r for p, r in found), found


def edit_poses(scene_dir, fn):
    poses = yaml.safe_load(layout.pose_data_path(scene_dir).read_text())
    fn(poses)
    layout.pose_data_path(scene_dir).write_text(yaml.safe_dump(poses))


def test_clean_dataset_has_no_problem(scene):
    assert problems_of(scene) == []


def test_missing_png(scene):
    layout.depth_path(scene, 1).unlink()
    assert_one(scene, layout.depth_path(scene, 1), "missing")


def test_corrupt_png(scene):
    layout.rgb_path(scene, 2).write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    assert_one(scene, layout.rgb_path(scene, 2), "corrupt")


def test_wrong_dtype(scene):
    write_png(layout.depth_path(scene, 0), np.ones((60, 80), np.uint8))
    assert_one(scene, layout.depth_path(scene, 0), "uint16")


def test_wrong_shape(scene):
    write_png(layout.depth_path(scene, 0), np.ones((60, 80, 3), np.uint16))
    assert_one(scene, layout.depth_path(scene, 0), "one channel")
    write_png(layout.mask_path(scene, 1), np.ones((60, 80, 3), np.uint8))
    assert_one(scene, layout.mask_path(scene, 1), "one channel")


def test_rgb_depth_size_mismatch(scene):
    write_depth(layout.depth_path(scene, 0), np.ones((30, 40), np.float32))
    assert_one(scene, layout.depth_path(scene, 0), "but rgb is 80x60")


def test_empty_mask(scene):
    write_mask(layout.mask_path(scene, 2), np.zeros((60, 80), bool))
    assert_one(scene, layout.mask_path(scene, 2), "empty")


def test_mask_with_bad_values(scene):
    write_png(layout.mask_path(scene, 2), np.full((60, 80), 7, np.uint8))
    assert_one(scene, layout.mask_path(scene, 2), "0/1")


def test_pose_not_a_rotation(scene):
    edit_poses(scene, lambda p: p[1]["camera_to_world"]["quaternion"].update(w=5.0))
    assert_one(scene, layout.pose_data_path(scene), "not a rotation")


def test_pose_nan(scene):
    edit_poses(scene, lambda p: p[0]["camera_to_world"]["translation"].update(x=float("nan")))
    assert_one(scene, layout.pose_data_path(scene), "NaN")


def test_camera_info_missing_and_malformed(scene):
    info = layout.camera_info_path(scene)
    text = info.read_text()
    info.write_text(text.replace("image_width", "width"))
    assert_one(scene, info, "image_width")
    info.write_text("{{{")
    assert_one(scene, info, "malformed YAML")
    info.write_text(text.replace("cols: 3", "cols: 4"))
    assert_one(scene, info, "3x3")
    info.unlink()
    assert_one(scene, info, "missing")


def test_camera_info_nan(scene):
    info = layout.camera_info_path(scene)
    data = yaml.safe_load(info.read_text())
    data["camera_matrix"]["data"][0] = float("inf")
    info.write_text(yaml.safe_dump(data))
    assert_one(scene, info, "NaN or inf")


def test_pose_data_malformed(scene):
    layout.pose_data_path(scene).write_text("0: {camera_to_world: [")
    assert_one(scene, layout.pose_data_path(scene), "malformed YAML")
    layout.pose_data_path(scene).write_text("zero: {}\n")
    assert_one(scene, layout.pose_data_path(scene), "not an integer")


def test_listed_but_missing_and_on_disk_but_unlisted(scene):
    edit_poses(scene, lambda p: p.update({9: p[0]}) or p.pop(2))
    found = problems_of(scene)
    assert (layout.rgb_path(scene, 9), "frame 9 is listed in pose_data.yaml but missing") in found
    assert any(p == layout.rgb_path(scene, 2) and "not listed" in r for p, r in found)


def test_size_disagrees_with_camera_info(scene):
    info = layout.camera_info_path(scene)
    info.write_text(info.read_text().replace("image_width: 80", "image_width: 81"))
    assert_one(scene, layout.rgb_path(scene, 0), "camera_info.yaml says 81x60")


def test_every_problem_is_reported_at_once(scene):
    layout.rgb_path(scene, 0).write_bytes(b"")
    write_mask(layout.mask_path(scene, 1), np.zeros((60, 80), bool))
    assert len(problems_of(scene)) == 2


def test_cli_exit_status_and_output(scene, capsys):
    with pytest.raises(SystemExit) as ok:
        main(["check", str(scene.parent), "--quiet"])
    assert ok.value.code == 0
    layout.mask_path(scene, 0).unlink()
    with pytest.raises(SystemExit) as bad:
        main(["check", str(scene.parent), "--quiet"])
    assert bad.value.code == 1
    assert str(layout.mask_path(scene, 0)) in capsys.readouterr().out
