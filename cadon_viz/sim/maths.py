"""Pure maths of the simulated capture (numpy only, no pybullet).

Camera conversions between our convention (``cadon_viz.geometry``: x right,
y down, z forward, ``T_world_camera``) and OpenGL's (x right, y up, z
backward, column-major matrices as pybullet takes them), z-buffer to metric
depth, viewpoint sampling on a hemisphere, resting poses, and the per-pixel
ground truth (canonical coordinates, keypoint projection).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from cadon_viz.geometry import (
    backproject,
    invert_transform,
    look_at,
    project,
    sample_image,
    transform_points,
    visible_in,
)

# Our camera frame expressed in OpenGL's camera frame (flip y and z).
_CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


def gl_view_matrix(T_world_camera: np.ndarray) -> list[float]:
    """pybullet view matrix (16 floats, column-major) for an OpenCV-convention camera pose."""
    T_gl_world = _CV_TO_GL @ invert_transform(np.asarray(T_world_camera, dtype=np.float64))
    return [float(x) for x in T_gl_world.T.reshape(-1)]


def gl_projection_matrix(
    K: np.ndarray, width: int, height: int, near: float, far: float
) -> list[float]:
    """pybullet projection matrix (column-major) reproducing the pinhole ``K`` exactly.

    Pixel ``(col, row)`` covers normalised device coordinates around
    ``u = col`` with the image's first row at the top, as in
    :mod:`cadon_viz.geometry`; ``K[0, 1]`` (skew) is honoured.
    """
    fx, fy, cx, cy, s = K[0, 0], K[1, 1], K[0, 2], K[1, 2], K[0, 1]
    P = np.zeros((4, 4))
    P[0, 0] = 2.0 * fx / width
    P[0, 1] = -2.0 * s / width
    P[0, 2] = 1.0 - 2.0 * (cx + 0.5) / width
    P[1, 1] = 2.0 * fy / height
    P[1, 2] = 2.0 * (cy + 0.5) / height - 1.0
    P[2, 2] = -(far + near) / (far - near)
    P[2, 3] = -2.0 * far * near / (far - near)
    P[3, 2] = -1.0
    return [float(x) for x in P.T.reshape(-1)]


def zbuffer_to_depth(zbuffer: np.ndarray, near: float, far: float) -> np.ndarray:
    """Metric z depth (float32 metres) from OpenGL depth-buffer values in [0, 1].

    Values at the far plane (nothing rendered) become 0, "no return".
    """
    z = np.asarray(zbuffer, dtype=np.float64)
    depth = far * near / (far - (far - near) * z)
    return np.where(z < 1.0 - 1e-7, depth, 0.0).astype(np.float32)


def pose_matrix(position, quaternion_xyzw) -> np.ndarray:
    """4x4 transform from a position and an ``(x, y, z, w)`` quaternion (pybullet's order)."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(np.asarray(quaternion_xyzw, dtype=np.float64)).as_matrix()
    T[:3, 3] = np.asarray(position, dtype=np.float64)
    return T


def matrix_to_pos_quat(T: np.ndarray) -> tuple[list[float], list[float]]:
    """Inverse of :func:`pose_matrix`: ``(position, quaternion xyzw)`` as lists."""
    q = Rotation.from_matrix(np.asarray(T)[:3, :3]).as_quat()
    return [float(x) for x in T[:3, 3]], [float(x) for x in q]


def rot_z(angle: float) -> np.ndarray:
    return Rotation.from_euler("z", angle).as_matrix()


def rot_x(angle: float) -> np.ndarray:
    return Rotation.from_euler("x", angle).as_matrix()


def rot_y(angle: float) -> np.ndarray:
    return Rotation.from_euler("y", angle).as_matrix()


def resting_pose(
    vertices: np.ndarray, R: np.ndarray, xy: np.ndarray, table_z: float
) -> np.ndarray:
    """``T_world_object`` with rotation ``R`` whose lowest vertex touches the table at ``xy``."""
    z_min = float((np.asarray(vertices) @ R.T)[:, 2].min())
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = [xy[0], xy[1], table_z - z_min]
    return T


def footprint_radius(vertices: np.ndarray, R: np.ndarray) -> float:
    """Radius of the object's footprint on the table (horizontal extent after rotation)."""
    rotated = np.asarray(vertices) @ R.T
    return float(np.linalg.norm(rotated[:, :2], axis=1).max())


def hemisphere_viewpoints(
    rng: np.random.Generator,
    target: np.ndarray,
    count: int,
    radius: tuple[float, float],
    elevation_deg: tuple[float, float],
    azimuth_center: float,
    azimuth_span_deg: float,
    roll_deg: float = 10.0,
    target_jitter: float = 0.01,
) -> list[np.ndarray]:
    """Camera poses (``T_world_camera``) on a hemisphere around ``target``, looking at it.

    Args:
        rng: Random generator (the only source of randomness).
        target: Point looked at (world).
        count: Number of poses.
        radius: Range of camera distances in metres.
        elevation_deg: Range of elevations above the horizontal.
        azimuth_center: Central azimuth (radians) of the sampled sector.
        azimuth_span_deg: Full width of the sector.
        roll_deg: Maximum random roll about the viewing axis.
        target_jitter: Random offset of the look-at point (metres).
    """
    poses = []
    for _ in range(count):
        r = rng.uniform(*radius)
        el = np.deg2rad(rng.uniform(*elevation_deg))
        az = azimuth_center + np.deg2rad(rng.uniform(-0.5, 0.5) * azimuth_span_deg)
        eye = np.asarray(target) + r * np.array(
            [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)]
        )
        look = np.asarray(target) + rng.uniform(-target_jitter, target_jitter, size=3)
        T = look_at(eye, look)
        roll = np.deg2rad(rng.uniform(-roll_deg, roll_deg))
        T[:3, :3] = T[:3, :3] @ rot_z(roll)
        poses.append(T)
    return poses


def _rigid_apply(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``T @ p`` for ``(N, 3)`` points (contiguous rotation: numpy's fast matmul path)."""
    return points @ np.ascontiguousarray(T[:3, :3].T) + T[:3, 3]


def canonical_points(
    depth: np.ndarray,
    K: np.ndarray,
    T_world_camera: np.ndarray,
    instance_mask: np.ndarray,
    objects: dict[int, tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Canonical coordinates of the pixels of the listed objects, as pixel lists.

    Only pixels of the listed instances with depth are lifted (vectorised, per instance).

    Args:
        depth: ``(H, W)`` metric depth.
        K: Intrinsics.
        T_world_camera: Camera pose.
        instance_mask: ``(H, W)`` instance ids.
        objects: instance id -> ``(T_world_object, half_size)``; the canonical
            coordinate is the object-frame point divided by ``half_size``.

    Returns:
        ``rows (N,)``, ``cols (N,)`` and their canonical coordinates ``(N, 3)`` float64.
    """
    all_rows, all_cols, all_values = [], [], []
    for instance_id, (T_world_object, half_size) in objects.items():
        rows, cols = np.nonzero((instance_mask == instance_id) & (depth > 0))
        if len(rows) == 0:
            continue
        uv = np.stack([cols, rows], axis=-1).astype(np.float64)
        cam = backproject(uv, depth[rows, cols].astype(np.float64), K)
        T_object_camera = invert_transform(T_world_object) @ T_world_camera
        local = _rigid_apply(T_object_camera, cam)
        all_rows.append(rows)
        all_cols.append(cols)
        all_values.append(local / np.asarray(half_size, dtype=np.float64)[None, :])
    if not all_rows:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty, np.zeros((0, 3))
    return np.concatenate(all_rows), np.concatenate(all_cols), np.concatenate(all_values)


def canonical_coordinates(
    depth: np.ndarray,
    K: np.ndarray,
    T_world_camera: np.ndarray,
    instance_mask: np.ndarray,
    objects: dict[int, tuple[np.ndarray, np.ndarray]],
) -> np.ndarray:
    """Per-pixel canonical coordinates ``(H, W, 3)`` float32, NaN off the listed objects
    (arguments as :func:`canonical_points`)."""
    height, width = depth.shape
    out = np.full((height, width, 3), np.nan, dtype=np.float32)
    rows, cols, values = canonical_points(depth, K, T_world_camera, instance_mask, objects)
    out[rows, cols] = values
    return out


def project_keypoints(
    canonical_points: np.ndarray,
    T_world_object: np.ndarray,
    half_size: np.ndarray,
    K: np.ndarray,
    T_world_camera: np.ndarray,
    depth: np.ndarray,
    instance_mask: np.ndarray,
    instance_id: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Projects canonical keypoints of one instance into a frame.

    A keypoint is visible when :func:`cadon_viz.geometry.visible_in` agrees with
    the depth image and the pixel belongs to this instance.

    Returns:
        ``uv`` ``(N, 2)``, camera depth ``z`` ``(N,)`` and ``visible`` ``(N,)`` bool.
    """
    local = np.asarray(canonical_points, dtype=np.float64) * np.asarray(half_size)[None, :]
    world = transform_points(T_world_object, local)
    cam = transform_points(invert_transform(T_world_camera), world)
    uv, z = project(cam, K)
    visible = visible_in(uv, z, depth)
    owner = sample_image(instance_mask, np.nan_to_num(uv))
    return uv, z, visible & (owner == instance_id)
