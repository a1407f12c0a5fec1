"""Pure camera maths shared by every stage: back-projection, projection, rigid
transforms and occlusion tests.

Conventions (the Dense Object Nets / OpenCV ones):
    * Camera frame: x right, y down, z forward (looking along +z).
    * Pixel coordinates ``(u, v)``: ``u`` is the column, ``v`` the row, and the
      centre of pixel ``(col, row)`` sits at ``(u, v) = (col, row)``. A pixel
      therefore covers ``[col - 0.5, col + 0.5)``.
    * ``T_a_b`` is a 4x4 homogeneous matrix mapping points in frame ``b`` into
      frame ``a``: ``p_a = T_a_b @ p_b``.
    * Depth is the z coordinate in metres; 0 (or any non-positive / non-finite
      value) means "no return".

Every function accepts either numpy arrays or torch tensors (not mixed) with
arbitrary leading batch dimensions, and returns the same kind.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

Array = Any  # np.ndarray | torch.Tensor; kept loose so both flow through.


def _is_torch(x: Array) -> bool:
    return isinstance(x, torch.Tensor)


def _stack(xs: list[Array], axis: int = -1) -> Array:
    return torch.stack(xs, dim=axis) if _is_torch(xs[0]) else np.stack(xs, axis=axis)


def _like(value: Array, ref: Array) -> Array:
    """``value`` converted to the array kind, dtype and device of ``ref``."""
    if _is_torch(ref):
        return torch.as_tensor(value, dtype=ref.dtype, device=ref.device)
    return np.asarray(value, dtype=ref.dtype)


def transform_points(T_a_b: Array, points_b: Array) -> Array:
    """Applies a rigid transform to points.

    Args:
        T_a_b: ``(..., 4, 4)`` transform from frame b to frame a.
        points_b: ``(..., N, 3)`` points in frame b.

    Returns:
        ``(..., N, 3)`` points in frame a.
    """
    R = T_a_b[..., :3, :3]
    t = T_a_b[..., :3, 3]
    Rt = _swap_last(R)
    # A transposed view makes numpy's matmul take a slow strided path (10x on 300k points).
    Rt = Rt.contiguous() if _is_torch(Rt) else np.ascontiguousarray(Rt)
    return points_b @ Rt + t[..., None, :]


def _swap_last(x: Array) -> Array:
    return x.transpose(-1, -2) if _is_torch(x) else np.swapaxes(x, -1, -2)


def invert_transform(T: Array) -> Array:
    """Inverse of rigid transforms ``(..., 4, 4)`` without a general matrix inverse."""
    R = T[..., :3, :3]
    t = T[..., :3, 3:4]
    Rt = _swap_last(R)
    out = T.clone() if _is_torch(T) else T.copy()
    out[..., :3, :3] = Rt
    out[..., :3, 3:4] = -(Rt @ t)
    out[..., 3, :3] = 0
    out[..., 3, 3] = 1
    return out


def backproject(uv: Array, depth: Array, K: Array) -> Array:
    """Lifts pixels with known depth to 3D points in the camera frame.

    Args:
        uv: ``(..., N, 2)`` pixel coordinates (u = column, v = row).
        depth: ``(..., N)`` z depth in metres.
        K: ``(..., 3, 3)`` intrinsics.

    Returns:
        ``(..., N, 3)`` points in the camera frame.
    """
    fx = K[..., 0, 0, None]
    fy = K[..., 1, 1, None]
    cx = K[..., 0, 2, None]
    cy = K[..., 1, 2, None]
    skew = K[..., 0, 1, None]
    y = (uv[..., 1] - cy) / fy
    x = (uv[..., 0] - cx - skew * y) / fx
    return _stack([x * depth, y * depth, depth])


def project(points_cam: Array, K: Array) -> tuple[Array, Array]:
    """Projects camera-frame points to pixels.

    Args:
        points_cam: ``(..., N, 3)`` points in the camera frame.
        K: ``(..., 3, 3)`` intrinsics.

    Returns:
        ``uv`` of shape ``(..., N, 2)`` and depth ``z`` of shape ``(..., N)``.
        Points with ``z <= 0`` get non-finite or meaningless ``uv``; callers
        must mask them with ``z > 0``.
    """
    z = points_cam[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = points_cam[..., 0] / z
        y = points_cam[..., 1] / z
    u = K[..., 0, 0, None] * x + K[..., 0, 1, None] * y + K[..., 0, 2, None]
    v = K[..., 1, 1, None] * y + K[..., 1, 2, None]
    return _stack([u, v]), z


def pixel_grid(height: int, width: int, like: Array | None = None) -> Array:
    """All pixel centres of an image as ``(H * W, 2)`` ``(u, v)``, row-major."""
    if like is not None and _is_torch(like):
        v, u = torch.meshgrid(
            torch.arange(height, device=like.device, dtype=torch.float32),
            torch.arange(width, device=like.device, dtype=torch.float32),
            indexing="ij",
        )
        return torch.stack([u.reshape(-1), v.reshape(-1)], dim=-1)
    v, u = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    return np.stack([u.reshape(-1), v.reshape(-1)], axis=-1).astype(np.float64)


def depth_to_points(depth: Array, K: Array, T_world_camera: Array | None = None) -> Array:
    """Back-projects a whole ``(H, W)`` depth image to ``(H * W, 3)`` points.

    Invalid depths give rows of NaN, so the result stays aligned with the
    pixel grid. With ``T_world_camera`` the points are returned in the world.
    """
    height, width = depth.shape[-2:]
    uv = pixel_grid(height, width, depth)
    uv = _like(uv, depth)
    d = depth.reshape(-1)
    valid = valid_depth(d)
    pts = backproject(uv, d, K)
    nan = float("nan")
    pts = torch.where(valid[:, None], pts, nan) if _is_torch(pts) else np.where(
        valid[:, None], pts, nan
    )
    if T_world_camera is not None:
        pts = transform_points(T_world_camera, pts)
    return pts


def valid_depth(depth: Array) -> Array:
    """Boolean mask of usable depth values (finite and positive)."""
    if _is_torch(depth):
        return torch.isfinite(depth) & (depth > 0)
    return np.isfinite(depth) & (depth > 0)


def reproject(
    uv_a: Array,
    depth_a: Array,
    K_a: Array,
    T_world_a: Array,
    K_b: Array,
    T_world_b: Array,
) -> tuple[Array, Array]:
    """Maps pixels of camera A with known depth into camera B.

    Returns:
        ``uv_b`` ``(..., N, 2)`` and the depth of each point in camera B
        ``(..., N)``.
    """
    points_a = backproject(uv_a, depth_a, K_a)
    T_b_a = invert_transform(T_world_b) @ T_world_a
    points_b = transform_points(T_b_a, points_a)
    return project(points_b, K_b)


def sample_image(image: Array, uv: Array) -> Array:
    """Nearest-pixel lookup ``image[round(v), round(u)]`` for in-bounds ``uv``.

    Out-of-bounds coordinates are clamped; combine with :func:`in_image`.
    """
    height, width = image.shape[:2]
    if _is_torch(uv):
        col = torch.round(uv[..., 0]).long().clamp(0, width - 1)
        row = torch.round(uv[..., 1]).long().clamp(0, height - 1)
    else:
        col = np.clip(np.round(uv[..., 0]), 0, width - 1).astype(np.int64)
        row = np.clip(np.round(uv[..., 1]), 0, height - 1).astype(np.int64)
    return image[row, col]


def in_image(uv: Array, height: int, width: int) -> Array:
    """Whether each ``(u, v)`` rounds to a pixel inside an ``height x width`` image."""
    if _is_torch(uv):
        finite = torch.isfinite(uv).all(dim=-1)
    else:
        finite = np.isfinite(uv).all(axis=-1)
    u, v = uv[..., 0], uv[..., 1]
    return finite & (u >= -0.5) & (u < width - 0.5) & (v >= -0.5) & (v < height - 0.5)


def visible_in(
    uv_b: Array,
    z_b: Array,
    depth_b: Array,
    abs_tol: float = 0.005,
    rel_tol: float = 0.01,
) -> Array:
    """Occlusion test: is a point seen at ``uv_b`` with depth ``z_b`` by camera B?

    A point is visible when it projects inside the image in front of the camera
    and its depth agrees with B's depth image there, within
    ``abs_tol + rel_tol * z_b`` metres. Pixels with no depth return in B count
    as not visible (the point cannot be confirmed).

    Args:
        uv_b: ``(N, 2)`` projected pixel coordinates in B.
        z_b: ``(N,)`` depth of the points in B's frame.
        depth_b: ``(H, W)`` depth image of B in metres.
    """
    height, width = depth_b.shape[-2:]
    inside = in_image(uv_b, height, width) & (z_b > 0)
    observed = sample_image(depth_b, uv_b)
    ok = valid_depth(observed)
    err = abs(observed - z_b) if not _is_torch(z_b) else (observed - z_b).abs()
    return inside & ok & (err <= abs_tol + rel_tol * z_b)


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray | None = None) -> np.ndarray:
    """``T_world_camera`` of a camera at ``eye`` looking at ``target``.

    The camera's +z points at the target and its +y (image down) points as
    close to ``-up`` as possible.
    """
    eye = np.asarray(eye, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=np.float64)
    z = target - eye
    norm = np.linalg.norm(z)
    if norm < 1e-12:
        raise ValueError("look_at: eye and target coincide")
    z = z / norm
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:  # looking straight along up: pick any side axis
        x = np.cross(z, np.array([1.0, 0.0, 0.0]))
        if np.linalg.norm(x) < 1e-9:
            x = np.cross(z, np.array([0.0, 1.0, 0.0]))
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


def intrinsics_from_fov(width: int, height: int, hfov_deg: float) -> np.ndarray:
    """Pinhole ``K`` with square pixels and the principal point at the image centre."""
    f = 0.5 * width / np.tan(np.deg2rad(hfov_deg) / 2.0)
    return np.array(
        [[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]]
    )


def is_rotation(R: np.ndarray, tol: float = 1e-4) -> bool:
    """Whether ``R`` is a proper rotation (orthonormal, determinant +1)."""
    R = np.asarray(R, dtype=np.float64)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        return False
    return bool(
        np.allclose(R @ R.T, np.eye(3), atol=tol) and abs(np.linalg.det(R) - 1.0) < tol
    )
