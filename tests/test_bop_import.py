"""import-bop on a BOP fixture written by hand from the format's specification: the layout
it writes, `check`, the benchmark's keypoints, the CLI and the app's scene list."""

from __future__ import annotations

import numpy as np
import pytest
from test_bop_support import (
    HEIGHT,
    IMAGE_IDS,
    T_WORLD_OBJECT,
    WIDTH,
    K,
    model_vertices_mm,
    project_mm,
    render,
    write_bop_fixture,
)

from cadon_viz.bop.importer import ImportOptions, import_bop
from cadon_viz.data import Dataset, layout
from cadon_viz.data.check import check_dataset
from cadon_viz.data.files import read_yaml
from cadon_viz.data.keypoints import VISIBLE
from cadon_viz.eval.benchmark import build_benchmark
from cadon_viz.eval.pairs import evaluation_pairs
from cadon_viz.geometry import invert_transform


@pytest.fixture(scope="module")
def bop(tmp_path_factory):
    root = tmp_path_factory.mktemp("bop") / "fixture"
    return root, write_bop_fixture(root)


@pytest.fixture(scope="module")
def imported(bop, tmp_path_factory):
    out = tmp_path_factory.mktemp("imported") / "ds"
    summary = import_bop(bop[0], out, ImportOptions(progress=False))
    assert summary == {"scenes": ["test_000001", "test_000002", "test_000003"], "frames": 9}
    return Dataset.open(out)


def test_bop_import_checks_clean(imported):
    assert check_dataset(imported.root, progress=False) == []
    assert not (imported.root / ".import-bop.tmp").exists()


def test_bop_import_frames_depth_masks_intrinsics(bop, imported):
    _, truth = bop
    for scene_id, t in truth.items():
        scene = imported.scene(f"test_{scene_id:06d}")
        assert scene.indices == list(IMAGE_IDS)
        K_out, width, height = scene.camera
        assert (width, height) == (WIDTH, HEIGHT) and np.allclose(K_out, K)
        assert scene.meta.kind == ("single_object" if len(t.objects) == 1 else "multi_object")
        assert scene.meta.split == "test"
        for frame in scene.frames:
            rgb, depth, owner = render(t.T_world_camera[frame.index], t.objects)
            assert np.array_equal(frame.rgb(), rgb)
            # millimetres, whatever the BOP depth_scale was (0.1 in scene 1)
            assert np.abs(frame.depth() - depth).max() <= 0.0006
            assert np.array_equal(frame.instance_mask(), owner)
            assert np.array_equal(frame.mask(), owner > 0)


def test_bop_import_camera_poses_given_and_derived(bop, imported):
    _, truth = bop
    for scene_id, t in truth.items():
        scene = imported.scene(f"test_{scene_id:06d}")
        world = np.eye(4) if t.with_w2c else invert_transform(t.T_world_camera[IMAGE_IDS[0]])
        for frame in scene.frames:
            assert np.allclose(frame.T_world_camera, world @ t.T_world_camera[frame.index],
                               atol=1e-6)
        gt = scene.meta.ground_truth
        assert gt["camera_poses"] == ("cam_R_w2c/cam_t_w2c" if t.with_w2c
                                      else "from object poses")
        for iid, obj_id in enumerate(t.objects, start=1):
            assert gt["objects"][iid]["obj_id"] == obj_id
            assert np.allclose(gt["objects"][iid]["T_world_object"],
                               world @ T_WORLD_OBJECT[obj_id], atol=1e-6)


def test_bop_import_models_linked_not_copied(bop, imported):
    root, _ = bop
    scene = imported.scene("test_000002")
    for obj_id in (1, 2):
        link = scene.path / "processed" / "models" / f"obj_{obj_id:06d}.ply"
        assert link.is_symlink()
        assert link.resolve() == (root / "models" / f"obj_{obj_id:06d}.ply").resolve()
        assert scene.meta.ground_truth["objects"][obj_id]["model"] == str(link.resolve())
    assert [(o.object, o.category) for o in scene.meta.objects] == [
        ("obj_000001", "obj_000001"), ("obj_000002", "obj_000002")]


def test_bop_benchmark_keypoints_reproject_to_model_points(bop, imported):
    _, truth = bop
    content = build_benchmark(imported, frames_per_scene=3)
    assert len(content.images) == 9
    images = {i.id: i for i in content.images}
    instances = {i.id: i for i in content.instances}
    assert sum(k.visibility == VISIBLE for k in content.keypoints) > 0
    worst = 0.0
    for k in content.keypoints:
        inst = instances[k.instance]
        image = images[inst.image]
        t = truth[int(image.scene.split("_")[1])]
        obj_id = t.objects[inst.object_id - 1]
        T_co = invert_transform(t.T_world_camera[image.frame]) @ T_WORLD_OBJECT[obj_id]
        uv = project_mm(model_vertices_mm(obj_id), T_co)
        worst = max(worst, float(np.min(np.linalg.norm(uv - [k.u, k.v], axis=1))))
    assert worst < 1.0
    assert len(evaluation_pairs(content, "single_object")) > 0
    assert len(evaluation_pairs(content, "multi_object")) > 0


def test_bop_keypoint_visibility_follows_depth(bop, imported):
    """A keypoint marked visible lies on the depth image (15 mm) and in its mask."""
    scene = imported.scene("test_000002")
    truth = read_yaml(layout.projected_keypoints_path(scene.path))
    for index, per_instance in truth["frames"].items():
        frame = scene.frame(int(index))
        depth, ids = frame.depth(), frame.instance_mask()
        for iid, kps in per_instance.items():
            for u, v, z, visible in kps.values():
                r, c = int(round(v)), int(round(u))
                inside = 0 <= r < HEIGHT and 0 <= c < WIDTH
                ok = inside and ids[r, c] == iid and abs(depth[r, c] - z) <= 0.015
                assert visible == ok


def test_bop_categories_file_and_frame_selection(bop, tmp_path):
    root, _ = bop
    cats = tmp_path / "cats.yaml"
    cats.write_text("categories:\n  cube: [1]\n")
    import_bop(root, tmp_path / "a", ImportOptions(categories=cats, every=2, progress=False))
    ds = Dataset.open(tmp_path / "a")
    scene = ds.scene("test_000002")
    assert scene.indices == [0, 10]
    assert [(o.category, o.distractor) for o in scene.meta.objects] == [("cube", False),
                                                                        (None, True)]
    truth = read_yaml(layout.projected_keypoints_path(scene.path))
    assert list(truth["categories"]) == ["cube"] and list(truth["instances"]) == [1]
    import_bop(root, tmp_path / "b", ImportOptions(scenes=(2,), max_frames=2, progress=False))
    assert Dataset.open(tmp_path / "b").scene("test_000002").indices == [0, 10]


def test_bop_cli_import_check_benchmark(bop, tmp_path, capsys):
    from cadon_viz.cli import main

    root, _ = bop
    out = tmp_path / "ds"
    for args in (["import-bop", str(root), "--out", str(out), "--quiet"],
                 ["check", str(out), "--quiet"],
                 ["benchmark", str(out), "--out", str(tmp_path / "kp.json")]):
        with pytest.raises(SystemExit) as stop:
            main(args)
        assert stop.value.code == 0, capsys.readouterr().out
    assert "multi-object evaluation pairs" in capsys.readouterr().out


def test_bop_app_serves_imported_scenes(imported):
    from cadon_viz.viz.context import AppContext
    from cadon_viz.viz.models import standin_models

    ctx = AppContext.create(Dataset.open(imported.root), standin_models())
    keys = ctx.frame_keys()
    assert keys == [(f"test_{s:06d}", i) for s in (1, 2, 3) for i in IMAGE_IDS]
    record = ctx.frames.get(keys[4])
    assert record.rgb.shape == (HEIGHT, WIDTH, 3) and record.mask.any()
    assert ctx.mesh("test_000002") is None  # no TSDF until `cadon-viz reconstruct`
