"""Round trips of the Dense Object Nets layout and the loader's errors."""

import numpy as np
import pytest
import yaml

from cadon_viz.data import Dataset, DatasetError, ObjectInfo, SceneMeta, SceneWriter, layout
from cadon_viz.data.files import atomic_write_yaml
from cadon_viz.data.scene_files import (
    depth_to_mm,
    encode_canonical,
    read_canonical,
    write_canonical,
    write_depth,
    write_png,
)
from cadon_viz.geometry import intrinsics_from_fov, look_at
from cadon_viz.testing import write_sphere_scene


def test_write_then_read_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    K = intrinsics_from_fov(32, 24, 60)
    meta = SceneMeta(
        kind="multi_object",
        objects=(ObjectInfo(1, "can_0", "can"), ObjectInfo(2, "duck", None, distractor=True)),
        ground_truth={"objects": {1: {"size": [0.1, 0.1, 0.2]}}},
    )
    writer = SceneWriter(tmp_path / "scene_a", K, 32, 24, meta)
    written = {}
    for index in (4, 0, 17):  # non-contiguous, unordered
        rgb = rng.integers(0, 256, (24, 32, 3), dtype=np.uint8)
        depth = rng.uniform(0.2, 3.0, (24, 32)).astype(np.float32)
        depth[0, 0] = 0.0
        ids = rng.integers(0, 3, (24, 32))
        canon = rng.uniform(-1, 1, (24, 32, 3)).astype(np.float32)
        canon[ids == 0] = np.nan
        T = look_at(rng.normal(size=3) + 2, np.zeros(3))
        writer.write_frame(index, rgb, depth, ids > 0, T, instance_mask=ids, canonical=canon)
        written[index] = (rgb, depth, ids, canon, T)

    ds = Dataset.open(tmp_path)
    scene = ds.scene("scene_a")
    assert scene.indices == [0, 4, 17]
    assert scene.meta == meta
    for frame in scene.frames:
        rgb, depth, ids, canon, T = written[frame.index]
        np.testing.assert_array_equal(frame.rgb(), rgb)
        np.testing.assert_allclose(frame.depth(), depth, atol=0.0005 + 1e-6)
        assert frame.depth().dtype == np.float32 and frame.depth()[0, 0] == 0
        np.testing.assert_array_equal(frame.mask(), ids > 0)
        np.testing.assert_array_equal(frame.instance_mask(), ids)
        np.testing.assert_allclose(frame.canonical(), canon, atol=5e-5)
        np.testing.assert_allclose(frame.T_world_camera, T, atol=1e-9)
        np.testing.assert_allclose(frame.K, K)
        assert frame.rgb().flags.writeable is False  # cached arrays are read-only


def test_reads_plain_dense_object_nets_scene(tmp_path):
    """A scene written by the original tools: no scene.yaml, 0/1 masks, extra pose fields."""
    d = tmp_path / "2018-04-10-16-02-59"
    write_sphere_scene(d, n_frames=2)
    (d / "scene.yaml").unlink()
    poses = yaml.safe_load(layout.pose_data_path(d).read_text())
    for entry in poses.values():
        entry["timestamp"] = 1523390579
    layout.pose_data_path(d).write_text(yaml.safe_dump(poses))
    scene = Dataset.open(tmp_path).scenes[0]
    assert scene.meta == SceneMeta()
    assert len(scene.frames) == 2 and scene.frames[0].mask().any()


def test_resume_keeps_committed_frames(tmp_path):
    d = write_sphere_scene(tmp_path / "s", n_frames=3)
    K = intrinsics_from_fov(80, 60, 60.0)
    writer = SceneWriter(d, K, 80, 60, SceneMeta())
    assert writer.done == {0, 1, 2}


def test_writer_leaves_no_temporary_files(tmp_path):
    d = write_sphere_scene(tmp_path / "s", n_frames=2)
    assert not [p for p in d.rglob("*") if p.name.endswith(".tmp")]


def test_missing_dataset_and_empty_dataset(tmp_path):
    with pytest.raises(DatasetError, match="does not exist"):
        Dataset.open(tmp_path / "nope")
    with pytest.raises(DatasetError, match="no scenes found"):
        Dataset.open(tmp_path)


def _frame_error(scene_dir, loader):
    frame = Dataset.open(scene_dir.parent).scenes[0].frames[0]
    with pytest.raises(DatasetError) as info:
        getattr(frame, loader)()
    return info.value


def test_corrupt_png_names_the_file(tmp_path):
    d = write_sphere_scene(tmp_path / "s", n_frames=1)
    path = layout.rgb_path(d, 0)
    path.write_bytes(path.read_bytes()[:40])
    err = _frame_error(d, "rgb")
    assert err.path == path and str(path) in str(err) and "corrupt" in str(err)


def test_wrong_depth_dtype_names_the_file(tmp_path):
    d = write_sphere_scene(tmp_path / "s", n_frames=1)
    write_png(layout.depth_path(d, 0), np.zeros((60, 80), np.uint8))
    err = _frame_error(d, "depth")
    assert str(layout.depth_path(d, 0)) in str(err) and "uint16" in str(err)


def test_size_mismatch_names_the_file(tmp_path):
    d = write_sphere_scene(tmp_path / "s", n_frames=1)
    write_depth(layout.depth_path(d, 0), np.ones((30, 40), np.float32))
    err = _frame_error(d, "depth")
    assert str(layout.depth_path(d, 0)) in str(err) and "40x30" in str(err)


def test_bad_quaternion_names_the_pose_file(tmp_path):
    d = write_sphere_scene(tmp_path / "s", n_frames=2)
    poses = yaml.safe_load(layout.pose_data_path(d).read_text())
    poses[1]["camera_to_world"]["quaternion"]["w"] = 3.0
    layout.pose_data_path(d).write_text(yaml.safe_dump(poses))
    with pytest.raises(DatasetError) as info:
        _ = Dataset.open(tmp_path).scenes[0].frames
    assert str(layout.pose_data_path(d)) in str(info.value)
    assert "frame 1" in str(info.value) and "not a rotation" in str(info.value)


def test_malformed_yaml_is_a_dataset_error(tmp_path):
    d = write_sphere_scene(tmp_path / "s", n_frames=1)
    layout.camera_info_path(d).write_text("camera_matrix: [1, 2\n  image_width: :")
    with pytest.raises(DatasetError) as info:
        _ = Dataset.open(tmp_path).scenes[0].frames
    assert str(layout.camera_info_path(d)) in str(info.value) and "malformed" in str(info.value)


def test_missing_camera_matrix_field(tmp_path):
    d = write_sphere_scene(tmp_path / "s", n_frames=1)
    layout.camera_info_path(d).write_text("image_width: 80\nimage_height: 60\n")
    with pytest.raises(DatasetError, match="camera_matrix"):
        _ = Dataset.open(tmp_path).scenes[0].camera


def test_split_round_trip_and_training_sequences(tmp_path):
    write_sphere_scene(tmp_path / "a", n_frames=1)
    d = write_sphere_scene(tmp_path / "b", n_frames=1)
    meta = SceneMeta(objects=(ObjectInfo(1, "s", "sphere"),), split="test")
    atomic_write_yaml(layout.scene_meta_path(d), meta.to_dict())
    ds = Dataset.open(tmp_path)
    assert ds.scene("b").meta.split == "test"
    assert [s.name for s in ds.training_sequences()] == ["a"]
    atomic_write_yaml(layout.scene_meta_path(d), {"split": "val"})
    with pytest.raises(DatasetError, match="split must be train or test"):
        _ = Dataset.open(tmp_path).scene("b").meta


def test_depth_to_mm_rounds_and_zeroes_what_a_png_cannot_hold():
    depth = np.array([[0.0, 0.0004, 0.0005, 1.2344, 65.535, 65.5356],
                      [-1.0, np.nan, np.inf, -np.inf, 3.0, 0.001]], dtype=np.float32)
    mm = depth_to_mm(depth)
    assert mm.dtype == np.uint16
    assert mm.tolist() == [[0, 0, 0, 1234, 65535, 0], [0, 0, 0, 0, 3000, 1]]


def test_canonical_written_encoded_or_as_floats_reads_back_the_same(tmp_path):
    rng = np.random.default_rng(0)
    coords = np.full((6, 8, 3), np.nan, dtype=np.float32)
    coords[1:4, 2:6] = rng.uniform(-1.2, 1.2, (3, 4, 3))  # beyond [-1, 1] is clipped
    encoded = np.zeros(coords.shape, np.uint16)
    on = np.isfinite(coords[..., 0])
    encoded[on] = encode_canonical(coords[on])
    write_canonical(tmp_path / "a.png", coords)
    write_canonical(tmp_path / "b.png", encoded)
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    back = read_canonical(tmp_path / "a.png")
    assert np.isnan(back[~on]).all()
    np.testing.assert_allclose(back[on], np.clip(coords[on], -1, 1), atol=4e-5)
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        write_canonical(tmp_path / "c.png", coords[..., 0])


def test_dataset_error_survives_pickling():
    import pickle

    from cadon_viz.data.errors import DatasetError

    err = pickle.loads(pickle.dumps(DatasetError("scene/x.png", "file is missing")))
    assert isinstance(err, DatasetError) and str(err) == "scene/x.png: file is missing"
    assert err.reason == "file is missing" and err.problems[0].reason == "file is missing"
