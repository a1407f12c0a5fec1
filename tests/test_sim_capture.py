"""Simulated capture end to end: camera conventions, ground truth, determinism, resume."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cadon_viz.data import Dataset, DatasetError, layout
from cadon_viz.data.files import read_yaml
from cadon_viz.data.scene_files import read_pose_data
from cadon_viz.geometry import (
    depth_to_points,
    in_image,
    intrinsics_from_fov,
    invert_transform,
    look_at,
    pixel_grid,
    reproject,
    sample_image,
    transform_points,
    visible_in,
)
from cadon_viz.sim import maths
from cadon_viz.sim.objects import procedural_set
from cadon_viz.sim.presets import generate_dataset
from cadon_viz.sim.world import World

YCB = Path(__file__).resolve().parents[2] / "shared" / "meshes" / "ycb"
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "tiny"
    generate_dataset(out, "tiny", seed=0, width=128, height=96, progress=False)
    return out


def _digest(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*.png"))}


def test_backprojected_depth_lands_on_the_object_surface(tmp_path):
    """The written camera pose is the rendering pose: depth lifts onto the box's faces."""
    objs = procedural_set(tmp_path, ("book",), 1, distractors=False)
    book = objs.objects[0]
    with World() as world:
        R = maths.rot_z(0.7) @ maths.rot_x(np.pi / 2)  # standing on its tail, turned
        T_obj = maths.resting_pose(book.vertices, R, np.array([0.02, -0.03]), 0.625)
        body = world.add_object(book, T_obj)
        K = intrinsics_from_fov(120, 90, 60.0)
        target = look_at(np.array([-0.25, -0.2, 0.95]), T_obj[:3, 3])
        reached = world.reach(target)
        assert reached is not None, "the Panda should reach this viewpoint"
        T_cam, q = reached
        np.testing.assert_allclose(T_cam[:3, 3], target[:3, 3], atol=0.005)
        world.set_arm(q)
        _, depth, seg = world.render(T_cam, K, 120, 90)
    on_book = (seg == body) & (depth > 0)
    assert on_book.sum() > 200
    # exact ray casting of the box in our camera convention must give the rendered depth
    uv = pixel_grid(90, 120)
    dirs = np.c_[(uv - K[:2, 2]) / np.diag(K)[:2], np.ones(len(uv))]  # camera z = 1 rays
    T_obj_cam = invert_transform(T_obj) @ T_cam
    o, d = T_obj_cam[:3, 3], dirs @ T_obj_cam[:3, :3].T
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (-book.half_size - o) / d, (book.half_size - o) / d
    t_near = np.minimum(t0, t1).max(axis=1)
    t_far = np.maximum(t0, t1).min(axis=1)
    hit = ((t_near <= t_far) & (t_near > 0)).reshape(90, 120)
    expected = np.where(hit, t_near.reshape(90, 120), 0.0)
    iou = (hit & on_book).sum() / (hit | on_book).sum()
    assert iou > 0.95
    both = hit & on_book
    err = np.abs(depth[both] - expected[both])
    assert np.median(err) < 2e-4 and np.quantile(err, 0.95) < 1e-3
    points = depth_to_points(depth, K, T_cam)[on_book.reshape(-1)]
    canon = transform_points(invert_transform(T_obj), points) / book.half_size
    assert np.quantile(np.abs(np.abs(canon).max(axis=1) - 1.0), 0.95) < 0.05


def test_dataset_layout_and_labels(tiny):
    ds = Dataset.open(tiny)
    assert [s.name for s in ds.by_kind("single_object")] == ["seq_000_can_01", "seq_001_mug_01"]
    clutter = ds.by_kind("multi_object")
    assert len(clutter) == 1 and any(o.distractor for o in clutter[0].meta.objects)
    for scene in ds:
        gt = scene.meta.ground_truth
        assert len(scene) == gt["frames"] > 0
        assert (scene.path / gt["keypoints"]).is_file()
        labelled = {o.instance_id: o for o in scene.meta.objects}
        for frame in scene.frames:
            ids = frame.instance_mask()
            assert set(np.unique(ids)) - {0} <= set(labelled)
            np.testing.assert_array_equal(frame.mask(), ids > 0)
            canon = frame.canonical()
            has = np.isfinite(canon[..., 0])
            on_category = np.isin(ids, [i for i, o in labelled.items() if not o.distractor])
            assert (has <= on_category).all() and has.sum() >= 0.95 * on_category.sum()
            assert np.nanmax(np.abs(canon)) <= 1.0


def test_canonical_coordinates_agree_across_frames(tiny):
    """A pixel's canonical coordinate matches the one at its reprojection in another frame."""
    checked = 0
    for scene in Dataset.open(tiny).by_kind("single_object"):
        frames = scene.frames
        for a, b in zip(frames, frames[1:], strict=False):
            depth_a, canon_a, canon_b = a.depth(), a.canonical(), b.canonical()
            uv = pixel_grid(a.height, a.width)
            sel = np.isfinite(canon_a.reshape(-1, 3)[:, 0]) & (depth_a.reshape(-1) > 0)
            uv_b, z_b = reproject(uv[sel], depth_a.reshape(-1)[sel], a.K, a.T_world_camera,
                                  b.K, b.T_world_camera)
            seen = visible_in(uv_b, z_b, b.depth(), abs_tol=0.003, rel_tol=0.0)
            seen &= np.isfinite(sample_image(canon_b, uv_b)[:, 0])
            if seen.sum() < 20:
                continue
            err = np.linalg.norm(canon_a.reshape(-1, 3)[sel][seen]
                                 - sample_image(canon_b, uv_b[seen]), axis=1)
            assert np.median(err) < 0.04, (scene.name, a.index, b.index)
            assert np.quantile(err, 0.8) < 0.12
            checked += 1
    assert checked >= 2


def test_keypoint_visibility_agrees_with_depth(tiny):
    n_visible = 0
    for scene in Dataset.open(tiny):
        kp = read_yaml(layout.projected_keypoints_path(scene.path))
        assert kp["format"] == "cadon_viz.sim.keypoints/1"
        assert sorted(kp["frames"]) == scene.indices
        for frame in scene.frames:
            depth, ids = frame.depth(), frame.instance_mask()
            for instance_id, kps in kp["frames"][frame.index].items():
                uv = np.array([v[:2] for v in kps.values()])
                z = np.array([v[2] for v in kps.values()])
                flags = np.array([v[3] for v in kps.values()])
                expected = visible_in(uv, z, depth) & in_image(uv, frame.height, frame.width)
                expected &= sample_image(ids, np.nan_to_num(uv)) == instance_id
                np.testing.assert_array_equal(flags, expected)
                n_visible += int(flags.sum())
                # projection is consistent with the pose in scene.yaml
                T_obj = np.array(scene.meta.ground_truth["objects"][instance_id]["T_world_object"])
                half = np.array(scene.meta.ground_truth["objects"][instance_id]["half_size"])
                canon = np.array(list(kp["categories"][kp["instances"][instance_id]["category"]]
                                      .values()))
                uv2, z2, _ = maths.project_keypoints(canon, T_obj, half, frame.K,
                                                     frame.T_world_camera, depth, ids, instance_id)
                np.testing.assert_allclose(uv2, uv, atol=2e-3)
    assert n_visible > 10


def test_same_seed_gives_identical_files_and_other_seed_differs(tiny, tmp_path):
    again = tmp_path / "again"
    generate_dataset(again, "tiny", seed=0, width=128, height=96, progress=False)
    assert _digest(again) == _digest(tiny)
    assert (again / "clutter_000" / "scene.yaml").read_bytes() == \
        (tiny / "clutter_000" / "scene.yaml").read_bytes()
    other = tmp_path / "other"
    generate_dataset(other, "tiny", seed=1, width=128, height=96, progress=False)
    assert _digest(other) != _digest(tiny)


def _poses_equal(a: Path, b: Path) -> None:
    for pose_file in sorted(a.rglob("pose_data.yaml")):
        pa = read_pose_data(pose_file)
        pb = read_pose_data(b / pose_file.relative_to(a))
        assert pa.keys() == pb.keys()
        for i in pa:
            np.testing.assert_allclose(pa[i], pb[i], atol=1e-12)


def test_killed_generate_resumes_to_the_same_result(tiny, tmp_path):
    out = tmp_path / "resumed"
    cmd = [sys.executable, "-m", "cadon_viz.cli", "generate", "--out", str(out),
           "--preset", "tiny", "--seed", "0", "--width", "128", "--height", "96"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    first_pose = out / "seq_000_can_01" / "processed" / "images" / "pose_data.yaml"
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and proc.poll() is None:
        if first_pose.is_file() and len(read_pose_data(first_pose)) >= 1:
            break
        time.sleep(0.01)
    assert proc.poll() is None, "generate finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = sum(len(read_pose_data(p)) for p in out.rglob("pose_data.yaml"))
    assert partial < 8
    # generous: the resumed run is seconds idle, minutes on a machine busy with trainings
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert _digest(out) == _digest(tiny)
    for name in ("scene.yaml", "processed/ground_truth/keypoints.yaml"):
        for scene in tiny.iterdir():
            assert (out / scene.name / name).read_bytes() == (scene / name).read_bytes()
    _poses_equal(out, tiny)
    again = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert "3 scene(s) already complete" in again.stdout


def test_cli_reports_bad_input(tmp_path, capsys):
    from cadon_viz.cli import main

    with pytest.raises(SystemExit) as e:
        main(["generate", "--out", str(tmp_path / "x"), "--preset", "nope"])
    assert e.value.code == 1 and "unknown preset" in capsys.readouterr().out
    cats = tmp_path / "cats.yaml"
    cats.write_text("categories: {can: [a]}\n")
    with pytest.raises(SystemExit):
        main(["generate", "--out", str(tmp_path / "x"), "--meshes", str(tmp_path / "missing"),
              "--categories", str(cats)])
    assert "missing" in capsys.readouterr().out


@pytest.mark.skipif(not YCB.is_dir(), reason=f"YCB meshes not found at {YCB} (test data only)")
def test_user_mesh_set_from_ycb_folders(tmp_path):
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    for name in ("tuna_fish_can", "pudding_box", "lemon"):  # links: never copy the scans
        (meshes / name).symlink_to(YCB / name, target_is_directory=True)
    cats = tmp_path / "categories.yaml"
    cats.write_text("categories:\n  can: [tuna_fish_can]\n  box: [pudding_box]\n"
                    "distractors: [lemon]\n"
                    "keypoints:\n  box: {top_center: [0, 0, 1], corner: [1, 1, 1]}\n")
    out = tmp_path / "ycb"
    summary = generate_dataset(out, "tiny", seed=0, width=96, height=72, meshes=meshes,
                               categories=cats, progress=False)
    assert summary["frames"] > 0
    ds = Dataset.open(out)
    assert {o.category for s in ds for o in s.meta.objects} == {"can", "box", None}
    for scene in ds.by_kind("single_object"):
        frame = scene.frames[0]
        canon, ids = frame.canonical(), frame.instance_mask()
        assert (ids == 1).sum() > 30
        assert np.nanmax(np.abs(canon)) <= 1.0
        colours = frame.rgb()[ids == 1]
        assert colours.std(axis=0).mean() > 3  # textured, not a flat untextured colour
    with pytest.raises(DatasetError, match="categories.yaml"):
        cats.write_text("categories:\n  can: [not_there]\n")
        generate_dataset(tmp_path / "bad", "tiny", meshes=meshes, categories=cats,
                         progress=False)


def test_worker_process_and_render_loop_write_the_same_dataset(tiny, tmp_path):
    inline = tmp_path / "inline"
    generate_dataset(inline, "tiny", seed=0, width=128, height=96, progress=False, workers=0)
    assert _digest(inline) == _digest(tiny)
    for scene in tiny.iterdir():
        name = "processed/ground_truth/keypoints.yaml"
        assert (inline / scene.name / name).read_bytes() == (scene / name).read_bytes()


def test_a_scene_with_fewer_reachable_views_than_planned_is_complete(tmp_path):
    from dataclasses import replace

    from cadon_viz.sim import capture
    from cadon_viz.sim.presets import scene_rng

    objs = procedural_set(tmp_path / "assets", ("can",), 1, distractors=False)
    K = intrinsics_from_fov(64, 48, 60.0)
    with World(renderer="tiny") as world:
        plan = capture.plan_sequence("s", objs.objects[0], objs, 3, scene_rng(0, 0),
                                     world.config.table_z, np.pi)
        reachable = [T for T in plan.candidates if world.reach(T) is not None]
        # two reachable candidates and an unreachable one (far above the robot) for 5 frames
        far = np.eye(4)
        far[:3, 3] = [0.0, 0.0, 3.0]
        plan = replace(plan, candidates=(reachable[0], far, reachable[1]), frames=5)
        n = capture.capture_scene(world, plan, objs, tmp_path / "s",
                                  capture.CameraSpec(K, 64, 48))
    assert n == 2
    meta = read_yaml(layout.scene_meta_path(tmp_path / "s"))
    assert meta["ground_truth"]["frames"] == 2
    assert capture.scene_complete(tmp_path / "s")
