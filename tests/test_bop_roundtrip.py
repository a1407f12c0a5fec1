"""export-bop then import-bop gives back the simulated captures; the pure helpers."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from cadon_viz.bop import convert, format, ply
from cadon_viz.bop.exporter import export_bop
from cadon_viz.bop.importer import ImportOptions, import_bop
from cadon_viz.data import Dataset, DatasetError
from cadon_viz.data.files import atomic_write_yaml, read_yaml
from cadon_viz.geometry import invert_transform, look_at


def test_bop_export_import_round_trip(tiny_sim, tmp_path):
    bop = tmp_path / "bop"
    summary = export_bop(tiny_sim, bop, progress=False)
    original = Dataset.open(tiny_sim)
    assert list(summary["scenes"].values()) == [s.name for s in original]
    # what bop_toolkit reads: integer obj ids, mm, row-major R, depth_scale, mask_visib
    info = json.loads(format.models_info_path(bop).read_text())
    assert all(format.model_path(bop, int(i)).is_file() for i in info)
    cam = json.loads((bop / "test" / "000001" / "scene_camera.json").read_text())
    first = next(iter(cam.values()))
    assert set(first) == {"cam_K", "depth_scale", "cam_R_w2c", "cam_t_w2c"}
    gt = json.loads((bop / "test" / "000001" / "scene_gt.json").read_text())
    assert all(isinstance(g["obj_id"], int) for g in next(iter(gt.values())))
    assert (bop / "test" / "000001" / "mask_visib" / "000000_000000.png").is_file()

    import_bop(bop, tmp_path / "back", ImportOptions(progress=False))
    back = Dataset.open(tmp_path / "back")
    assert len(back) == len(original)
    for a, b in zip(original, back, strict=True):
        assert b.name == f"test_{list(summary['scenes'].values()).index(a.name) + 1:06d}"
        assert b.meta.kind == a.meta.kind and b.indices == a.indices
        assert [(o.object, o.category, o.distractor) for o in b.meta.objects] == [
            (o.object, o.category, o.distractor) for o in a.meta.objects]
        (Ka, wa, ha), (Kb, wb, hb) = a.camera, b.camera
        assert (wa, ha) == (wb, hb) and np.allclose(Ka, Kb, atol=1e-9)
        for fa, fb in zip(a.frames, b.frames, strict=True):
            assert np.array_equal(fa.rgb(), fb.rgb())
            assert np.array_equal(fa.depth(), fb.depth())
            assert np.array_equal(fa.mask(), fb.mask())
            assert np.array_equal(fa.instance_mask(), fb.instance_mask())
            assert np.allclose(fa.T_world_camera, fb.T_world_camera, atol=1e-9)
        truth_a, truth_b = a.meta.ground_truth["objects"], b.meta.ground_truth["objects"]
        for o in a.meta.objects:
            assert np.allclose(truth_a[o.instance_id]["T_world_object"],
                               truth_b[o.instance_id]["T_world_object"], atol=1e-9)


def test_bop_export_refuses_used_folder_and_scenes_without_poses(tiny_sim, tmp_path):
    from cadon_viz.errors import OptionError

    export_bop(tiny_sim, tmp_path / "bop", progress=False)
    with pytest.raises(OptionError, match="exists already; pass --force"):
        export_bop(tiny_sim, tmp_path / "bop", progress=False)
    export_bop(tiny_sim, tmp_path / "bop", force=True, progress=False)
    real = tmp_path / "real"
    shutil.copytree(Dataset.open(tiny_sim).scenes[0].path, real / "seq")
    meta = read_yaml(real / "seq" / "scene.yaml")
    del meta["ground_truth"]
    atomic_write_yaml(real / "seq" / "scene.yaml", meta)
    with pytest.raises(DatasetError, match="scene.yaml: instance 1 has no ground_truth pose"):
        export_bop(real, tmp_path / "bop2", progress=False)


def test_bop_ply_reader_ascii_and_binary(tmp_path):
    vertices, faces = ply.box_mesh(np.array([1.0, 2.0, 3.0]))
    (tmp_path / "a.ply").write_text(ply.ply_text(vertices, faces))
    assert np.allclose(ply.read_ply_vertices(tmp_path / "a.ply"), vertices)
    header = (b"ply\nformat binary_little_endian 1.0\nelement vertex 8\nproperty float x\n"
              b"property float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
              b"property uchar blue\nelement face 12\nproperty list uchar int vertex_indices\n"
              b"end_header\n")
    rec = np.zeros(8, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("r", "u1"),
                             ("g", "u1"), ("b", "u1")])
    rec["x"], rec["y"], rec["z"] = vertices.T
    (tmp_path / "b.ply").write_bytes(header + rec.tobytes() + b"\x03" + b"\0" * 12 * 12)
    assert np.allclose(ply.read_ply_vertices(tmp_path / "b.ply"), vertices)
    (tmp_path / "c.ply").write_bytes(header + rec.tobytes()[:40])
    with pytest.raises(DatasetError, match="c.ply: PLY vertices unreadable"):
        ply.read_ply_vertices(tmp_path / "c.ply")


def test_bop_farthest_points():
    grid = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    points = np.vstack([grid, grid * 0.5 + 0.25])
    chosen = convert.farthest_points(points, 8)
    assert {tuple(p) for p in chosen} == {tuple(p) for p in grid}
    assert np.array_equal(convert.farthest_points(points, 8), chosen)  # deterministic
    assert len(convert.farthest_points(grid, 20)) == 8


def _gt(obj_id, T_wc, T_wo):
    return format.BopGt(obj_id, invert_transform(T_wc) @ T_wo)


def test_bop_derive_camera_poses_and_instances():
    T_wo = {1: np.eye(4), 2: np.eye(4)}
    T_wo[2][:3, 3] = [0.2, 0.0, 0.0]
    cams = [look_at(np.array([0.5, -0.5, 0.5]), np.zeros(3)),
            look_at(np.array([-0.4, -0.5, 0.6]), np.zeros(3)),
            look_at(np.array([0.0, 0.6, 0.5]), np.zeros(3))]
    # image 2 lists two copies of object 2 (two instances of one model) and not object 1
    gts = {0: (_gt(1, cams[0], T_wo[1]), _gt(2, cams[0], T_wo[2])),
           1: (_gt(2, cams[1], T_wo[2]),),
           2: (_gt(2, cams[2], T_wo[2]), _gt(2, cams[2], T_wo[1]))}
    poses, world = convert.derive_camera_poses(gts)
    for i, T in poses.items():
        assert np.allclose(T, invert_transform(cams[0]) @ cams[i], atol=1e-12)
    assert convert.assign_instances(gts) == {(1, 0): 1, (2, 0): 2, (2, 1): 3}
    assert set(world) == {(1, 0), (2, 0), (2, 1)}
    lonely = {0: gts[0], 1: (_gt(7, cams[1], T_wo[1]),)}
    with pytest.raises(ValueError, match="image 1 shares no object"):
        convert.derive_camera_poses(lonely)


def test_bop_parse_errors_name_image_and_field(tmp_path):
    path = tmp_path / "scene_camera.json"
    K = [1, 0, 0, 0, 1, 0, 0, 0, 1]
    with pytest.raises(DatasetError, match="image 3: missing depth_scale"):
        format.parse_scene_camera({"3": {"cam_K": K}}, path)
    with pytest.raises(DatasetError, match="cam_R_w2c and cam_t_w2c go together"):
        format.parse_scene_camera({"0": {"cam_K": K, "depth_scale": 1, "cam_R_w2c": K}}, path)
    with pytest.raises(DatasetError, match="images \\[1\\] have no cam_R_w2c"):
        format.parse_scene_camera({"0": {"cam_K": K, "depth_scale": 1, "cam_R_w2c": K,
                                         "cam_t_w2c": [0, 0, 0]},
                                   "1": {"cam_K": K, "depth_scale": 1}}, path)
    with pytest.raises(DatasetError, match="key 'a' is not an integer image id"):
        format.parse_scene_gt({"a": []}, path)
    with pytest.raises(DatasetError, match="entry 0: missing cam_t_m2c"):
        format.parse_scene_gt({"0": [{"obj_id": 1, "cam_R_m2c": K}]}, path)
    with pytest.raises(DatasetError, match="cam_t_m2c must be a list of 3 numbers"):
        format.parse_scene_gt({"0": [{"obj_id": 1, "cam_R_m2c": K, "cam_t_m2c": [1]}]}, path)
    cats = tmp_path / "cats.yaml"
    cats.write_text("categories: {a: [1], b: [1]}\n")
    with pytest.raises(DatasetError, match="obj_id 1 is listed under 'a' and 'b'"):
        format.read_categories(cats, {1})
