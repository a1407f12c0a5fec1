"""``cadon-viz check`` catches data a real sensor or a hand-written converter gets wrong:
depth in metres, a camera matrix stored column by column or with K[2][2] = 0, a frame
listed twice, instance masks of another size than the image."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from bad_input_support import run_cli

from cadon_viz.data import layout
from cadon_viz.data.check import check_dataset
from cadon_viz.data.scene_files import read_depth, read_pose_data
from cadon_viz.testing import write_sphere_scene


@pytest.fixture
def ds(tmp_path) -> Path:
    write_sphere_scene(tmp_path / "ds" / "s", n_frames=4, width=48, height=36)
    return tmp_path / "ds"


def _found(root: Path) -> list[tuple[Path, str]]:
    return [(p.path, p.reason) for p in check_dataset(root, progress=False)]


def test_a_good_scene_has_no_problem(ds):
    assert _found(ds) == []


def test_depth_in_metres_stored_as_uint16_is_reported(capsys, ds):
    scene = ds / "s"
    for index in read_pose_data(layout.pose_data_path(scene)):
        path = layout.depth_path(scene, index)
        cv2.imwrite(str(path), np.round(read_depth(path)).astype(np.uint16))
    found = _found(ds)
    assert any(p == layout.images_dir(scene) and "depth images read as 1 mm" in r
               and "millimetres" in r for p, r in found), found
    code, text = run_cli(capsys, "check", ds)
    assert code == 1 and "depth images read as" in text


def test_depth_far_too_small_for_the_cameras_spread_is_reported(ds):
    scene = ds / "s"
    for index in read_pose_data(layout.pose_data_path(scene)):
        path = layout.depth_path(scene, index)
        millimetres = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        cv2.imwrite(str(path), (millimetres // 20).astype(np.uint16))  # 2.5 cm, 1.2 m ring
    found = _found(ds)
    assert any("while the cameras move over 1.2 m" in r for _, r in found), found


def _edit_camera(scene: Path, fn) -> Path:
    path = layout.camera_info_path(scene)
    info = yaml.safe_load(path.read_text())
    fn(info["camera_matrix"])
    path.write_text(yaml.safe_dump(info))
    return path


def test_a_column_major_camera_matrix_is_reported(ds):
    def transpose(cm):
        cm["data"] = np.asarray(cm["data"]).reshape(3, 3).T.ravel().tolist()

    path = _edit_camera(ds / "s", transpose)
    found = _found(ds)
    assert any(p == path and "stored column by column" in r and "row by row" in r
               for p, r in found), found


def test_a_camera_matrix_whose_last_row_is_not_0_0_1_is_reported(ds):
    def zero(cm):
        cm["data"][8] = 0.0

    path = _edit_camera(ds / "s", zero)
    found = _found(ds)
    assert any(p == path and "last row is [0, 0, 0], must be [0, 0, 1]" in r
               for p, r in found), found


def test_a_principal_point_outside_the_image_is_reported(ds):
    def shift(cm):
        cm["data"][2] = 480.0

    path = _edit_camera(ds / "s", shift)
    assert any(p == path and "principal point (480, " in r for p, r in _found(ds))


def test_a_frame_listed_twice_in_pose_data_is_reported(ds):
    path = layout.pose_data_path(ds / "s")
    text = path.read_text()
    first = text.split("\n1:")[0]  # frame 0's entry
    path.write_text(text + first.replace("0:", "2:", 1) + "\n")
    found = _found(ds)
    assert any(p == path and "frame 2 is listed 2 times (lines " in r
               and "only the last pose would be read" in r for p, r in found), found


def test_an_instance_mask_of_another_size_is_reported(ds):
    path = layout.instance_mask_path(ds / "s", 1)
    cv2.imwrite(str(path), np.ones((18, 24), np.uint16))
    found = _found(ds)
    assert (path, "instance mask is 24x18 but rgb is 48x36") in found, found
