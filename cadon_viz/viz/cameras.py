"""Camera maths of the 3D view: a pinhole camera's frustum, the distance that frames a
rectangle face on, and rotations as the quaternions viser's scene calls take."""

from __future__ import annotations

import numpy as np
from viser.transforms import SO3


def matrix_to_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` of a 3x3 rotation, ``w >= 0`` (viser's :class:`SO3`)."""
    q = SO3.from_matrix(np.asarray(R, np.float64)).wxyz
    return q if q[0] >= 0 else -q


def frustum_params(K: np.ndarray, width: int, height: int) -> tuple[float, float]:
    """Vertical field of view (radians) and aspect ratio of a pinhole camera."""
    fy = float(K[1, 1])
    return 2.0 * float(np.arctan2(height / 2.0, fy)), width / height


def frustum_corners(
    K: np.ndarray, width: int, height: int, T_world_camera: np.ndarray, depth: float
) -> np.ndarray:
    """World positions of the 4 image corners at ``depth`` metres, plus the centre, ``(5, 3)``."""
    uv = np.array([[-0.5, -0.5], [width - 0.5, -0.5], [width - 0.5, height - 0.5],
                   [-0.5, height - 0.5]])
    Kinv = np.linalg.inv(np.asarray(K, np.float64))
    rays = np.c_[uv, np.ones(4)] @ Kinv.T * depth
    pts = np.vstack([rays, np.zeros(3)])
    return pts @ T_world_camera[:3, :3].T + T_world_camera[:3, 3]


def fit_view(
    width: float, height: float, vfov: float, aspect: float, free: float = 0.68,
    margin: float = 1.1,
) -> tuple[float, float]:
    """Camera distance that shows a ``width x height`` rectangle face on, and the sideways
    shift of the look-at point that centres it in the left ``free`` fraction of the view
    (the control panel covers the rest).

    Returns:
        ``(distance, shift)`` in the rectangle's units; add ``shift`` to the look-at x.
    """
    tan_v = np.tan(vfov / 2)
    tan_h = tan_v * aspect
    d = max(width * margin / (2 * tan_h * free), height * margin / (2 * tan_v))
    visible = 2 * d * tan_h
    return float(d), float(visible * (1 - free) / 2)
