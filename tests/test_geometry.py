import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from cadon_viz import geometry as g


def random_pose(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    T[:3, 3] = rng.uniform(-1, 1, 3)
    return T


K = g.intrinsics_from_fov(640, 480, 60.0)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000))
def test_backproject_project_round_trip(seed):
    rng = np.random.default_rng(seed)
    uv = rng.uniform([0, 0], [639, 479], size=(50, 2))
    depth = rng.uniform(0.1, 5.0, size=50)
    pts = g.backproject(uv, depth, K)
    uv2, z = g.project(pts, K)
    np.testing.assert_allclose(uv2, uv, atol=1e-9)
    np.testing.assert_allclose(z, depth, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000))
def test_transform_inverse_round_trip(seed):
    T = random_pose(seed)
    pts = np.random.default_rng(seed).normal(size=(20, 3))
    back = g.transform_points(g.invert_transform(T), g.transform_points(T, pts))
    np.testing.assert_allclose(back, pts, atol=1e-10)
    np.testing.assert_allclose(g.invert_transform(T) @ T, np.eye(4), atol=1e-10)


def test_torch_and_numpy_agree():
    T_a, T_b = random_pose(1), random_pose(2)
    uv = np.random.default_rng(0).uniform(0, 400, size=(30, 2))
    d = np.random.default_rng(1).uniform(0.5, 2, size=30)
    uv_np, z_np = g.reproject(uv, d, K, T_a, K, T_b)
    t = lambda a: torch.as_tensor(a, dtype=torch.float64)  # noqa: E731
    uv_t, z_t = g.reproject(t(uv), t(d), t(K), t(T_a), t(K), t(T_b))
    assert isinstance(uv_t, torch.Tensor)
    np.testing.assert_allclose(uv_t.numpy(), uv_np, atol=1e-9)
    np.testing.assert_allclose(z_t.numpy(), z_np, atol=1e-12)


def test_batched_leading_dims():
    Ks = np.stack([K, K * np.array([[2, 1, 1], [1, 2, 1], [1, 1, 1]])])
    uv = np.random.default_rng(0).uniform(0, 300, size=(2, 7, 2))
    d = np.ones((2, 7))
    pts = g.backproject(uv, d, Ks)
    uv2, _ = g.project(pts, Ks)
    np.testing.assert_allclose(uv2, uv, atol=1e-9)


def test_reproject_identity_and_known_motion():
    T = random_pose(3)
    uv = np.array([[100.0, 200.0], [320.0, 240.0]])
    d = np.array([1.0, 2.0])
    uv2, z2 = g.reproject(uv, d, K, T, K, T)
    np.testing.assert_allclose(uv2, uv, atol=1e-9)
    # Camera B moved 0.1 m along A's +x: points move left by f * 0.1 / z pixels.
    T_b = T.copy()
    T_b[:3, 3] += T[:3, 0] * 0.1
    uv3, z3 = g.reproject(uv, d, K, T, K, T_b)
    np.testing.assert_allclose(uv3[:, 0], uv[:, 0] - K[0, 0] * 0.1 / d, atol=1e-9)
    np.testing.assert_allclose(z3, d, atol=1e-12)


def test_depth_to_points_marks_invalid_pixels():
    depth = np.array([[1.0, 0.0], [np.nan, 2.0]], dtype=np.float32)
    pts = g.depth_to_points(depth, K)
    assert pts.shape == (4, 3)
    assert np.isnan(pts[1]).all() and np.isnan(pts[2]).all()
    assert pts[0, 2] == pytest.approx(1.0) and pts[3, 2] == pytest.approx(2.0)


def test_visibility_detects_occlusion_and_bounds():
    depth_b = np.full((10, 10), 1.0, dtype=np.float32)
    depth_b[5, 5] = 0.5  # an occluder in front
    depth_b[2, 2] = 0.0  # no return
    uv = np.array([[3.0, 3.0], [5.0, 5.0], [2.0, 2.0], [20.0, 3.0], [3.0, 3.0]])
    z = np.array([1.0, 1.0, 1.0, 1.0, -1.0])
    vis = g.visible_in(uv, z, depth_b)
    assert vis.tolist() == [True, False, False, False, False]
    vis_t = g.visible_in(torch.tensor(uv), torch.tensor(z), torch.tensor(depth_b))
    assert vis_t.tolist() == vis.tolist()


def test_in_image_uses_pixel_centre_convention():
    uv = np.array([[-0.49, 0.0], [-0.51, 0.0], [9.49, 9.49], [9.5, 0.0]])
    assert g.in_image(uv, 10, 10).tolist() == [True, False, True, False]


def test_look_at_points_camera_z_at_target():
    T = g.look_at(np.array([1.0, 1.0, 1.0]), np.zeros(3))
    assert g.is_rotation(T[:3, :3])
    np.testing.assert_allclose(T[:3, 2], -np.ones(3) / np.sqrt(3), atol=1e-12)
    uv, z = g.project(g.transform_points(g.invert_transform(T), np.zeros((1, 3))), K)
    np.testing.assert_allclose(uv[0], K[:2, 2], atol=1e-9)
    assert T[2, 1] < 0  # image down points roughly to world down
    g.look_at(np.array([0, 0, 1.0]), np.zeros(3))  # straight down works too


def test_is_rotation():
    assert g.is_rotation(Rotation.random(random_state=0).as_matrix())
    assert not g.is_rotation(np.diag([1.0, 1.0, -1.0]))
    assert not g.is_rotation(np.eye(3) * 2)
    assert not g.is_rotation(np.full((3, 3), np.nan))
