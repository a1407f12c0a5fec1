"""What import-bop says about BOP files it cannot read: one error naming the file, and no
half-written scene left behind."""

from __future__ import annotations

import json
import shutil

import cv2
import numpy as np
import pytest
from test_bop_support import write_bop_fixture

from cadon_viz.bop.importer import TMP_DIR, ImportOptions, import_bop
from cadon_viz.data import DatasetError
from cadon_viz.errors import OptionError


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    root = tmp_path_factory.mktemp("bop_src") / "fixture"
    write_bop_fixture(root, multi_w2c=False)
    return root


@pytest.fixture
def bop(pristine, tmp_path):
    root = tmp_path / "bop"
    shutil.copytree(pristine, root)
    return root


def _fails(root, out, scenes=(2,)) -> DatasetError:
    with pytest.raises(DatasetError) as caught:
        import_bop(root, out, ImportOptions(scenes=scenes, progress=False))
    assert not (out / "test_000002").exists()  # nothing half-written
    assert not (out / TMP_DIR).exists()
    return caught.value


def _edit_json(path, edit) -> None:
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data))


def test_bop_error_missing_mask_visib(bop, tmp_path):
    missing = bop / "test" / "000002" / "mask_visib" / "000005_000001.png"
    missing.unlink()
    e = _fails(bop, tmp_path / "out", scenes=None)
    assert e.path == missing
    assert "mask_visib file is missing" in str(e)
    assert (tmp_path / "out" / "test_000001").is_dir()  # the scene before it is complete


def test_bop_error_depth_of_wrong_size(bop, tmp_path):
    bad = bop / "test" / "000002" / "depth" / "000005.png"
    cv2.imwrite(str(bad), np.ones((24, 32), np.uint16))
    e = _fails(bop, tmp_path / "out")
    assert str(e) == f"{bad}: depth image is 32x24, but the scene's rgb images are 64x48"


def test_bop_error_depth_not_16_bit(bop, tmp_path):
    bad = bop / "test" / "000002" / "depth" / "000010.png"
    cv2.imwrite(str(bad), np.ones((48, 64), np.uint8))
    assert "depth must be a one-channel 16-bit PNG" in str(_fails(bop, tmp_path / "out"))


def test_bop_error_pose_not_a_rotation(bop, tmp_path):
    gt = bop / "test" / "000002" / "scene_gt.json"
    _edit_json(gt, lambda d: d["5"][1].update(cam_R_m2c=[2 * x for x in d["5"][1]["cam_R_m2c"]]))
    e = _fails(bop, tmp_path / "out")
    assert e.path == gt
    assert e.reason.startswith("image 5, entry 1: cam_R_m2c is not a rotation")


def test_bop_error_camera_pose_not_a_rotation(bop, tmp_path):
    cam = bop / "test" / "000003" / "scene_camera.json"
    _edit_json(cam, lambda d: d["10"].update(cam_R_w2c=[1, 0, 0, 0, 1, 0, 0, 0, 0]))
    with pytest.raises(DatasetError, match="image 10: cam_R_w2c is not a rotation") as caught:
        import_bop(bop, tmp_path / "out", ImportOptions(scenes=(3,), progress=False))
    assert caught.value.path == cam


def test_bop_error_malformed_json(bop, tmp_path):
    cam = bop / "test" / "000002" / "scene_camera.json"
    cam.write_text(cam.read_text()[:-20])
    e = _fails(bop, tmp_path / "out", scenes=None)
    assert e.path == cam and e.reason.startswith("not valid JSON (line ")
    assert not (tmp_path / "out").exists()  # JSON is validated before any scene is written


def test_bop_error_malformed_models_info(bop, tmp_path):
    info = bop / "models" / "models_info.json"
    info.write_text("{")
    assert _fails(bop, tmp_path / "out").path == info


def test_bop_error_objects_disagree_on_camera(bop, tmp_path):
    gt = bop / "test" / "000002" / "scene_gt.json"

    def move(d):
        d["10"][1]["cam_t_m2c"][0] += 30.0  # object 2 moves 3 cm in the last image

    _edit_json(gt, move)
    e = _fails(bop, tmp_path / "out")
    assert e.path == gt
    assert "image 10: object 2 (entry 1) lies 30.0 mm" in e.reason
    assert "give cam_R_w2c/cam_t_w2c" in e.reason


def test_bop_error_unknown_obj_id_and_missing_model(bop, tmp_path):
    gt = bop / "test" / "000002" / "scene_gt.json"
    _edit_json(gt, lambda d: d["0"][1].update(obj_id=9))
    assert "entry 1: obj_id 9 is not in models_info.json" in str(_fails(bop, tmp_path / "a"))
    model = bop / "models" / "obj_000001.ply"
    model.unlink()
    with pytest.raises(DatasetError) as caught:
        import_bop(bop, tmp_path / "b", ImportOptions(scenes=(3,), progress=False))
    assert caught.value.path == model and "model file is missing" in str(caught.value)
    assert not (tmp_path / "b" / "test_000003").exists()


def test_bop_error_missing_rgb_and_split(bop, tmp_path):
    rgb = bop / "test" / "000002" / "rgb" / "000000.png"
    rgb.unlink()
    e = _fails(bop, tmp_path / "out")
    assert e.path == rgb and e.reason == "file is missing"
    with pytest.raises(DatasetError, match="split folder is missing"):
        import_bop(bop, tmp_path / "out", ImportOptions(split="val", progress=False))


def test_bop_error_options_and_existing_output(bop, tmp_path):
    out = tmp_path / "out"
    import_bop(bop, out, ImportOptions(scenes=(1,), progress=False))
    with pytest.raises(OptionError, match="exists already"):
        import_bop(bop, out, ImportOptions(scenes=(1,), progress=False))
    import_bop(bop, out, ImportOptions(scenes=(1,), every=3, force=True, progress=False))
    assert len(list((out / "test_000001" / "processed" / "images").glob("*_rgb.png"))) == 1
    with pytest.raises(OptionError, match="--scenes: no scene 7"):
        import_bop(bop, out, ImportOptions(scenes=(7,), progress=False))
    with pytest.raises(OptionError, match="--every: must be at least 1"):
        import_bop(bop, out, ImportOptions(every=0, progress=False))


def test_bop_error_cli_prints_one_line(bop, tmp_path, capsys):
    from cadon_viz.cli import main

    (bop / "test" / "000002" / "mask_visib" / "000000_000000.png").unlink()
    with pytest.raises(SystemExit) as stop:
        main(["import-bop", str(bop), "--out", str(tmp_path / "o"), "--scenes", "2", "--quiet"])
    assert stop.value.code == 1
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines == [f"ERROR {bop}/test/000002/mask_visib/000000_000000.png: mask_visib file "
                     f"is missing (every entry of scene_gt.json needs its visible mask)"]
