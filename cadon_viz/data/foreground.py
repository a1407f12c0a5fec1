"""Object pixels from depth alone: what stands above the support plane.

A robot's camera looks down at objects on a table. The table is the dominant plane in the
depth image, so a RANSAC plane fit on the back-projected points finds it without any label,
and the pixels standing more than ``min_height`` above it (on the camera's side) are
objects. A query restricted to those pixels cannot land on the table: the self-supervised
counterpart of Dense Object Nets' "masked" search, which uses ground-truth masks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from cadon_viz.data.scene import Frame


@dataclass(frozen=True)
class Plane:
    """``normal . x + offset = 0`` in camera coordinates, ``normal`` towards the camera."""

    normal: np.ndarray
    offset: float

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed distance of ``(N, 3)`` points from the plane, positive on the camera side."""
        return points @ self.normal + self.offset


def back_project(depth: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Camera-frame points ``(N, 3)`` of the pixels with depth, and their ``(N,)`` flat
    indices into the image."""
    height, width = depth.shape
    flat = np.flatnonzero(np.isfinite(depth) & (depth > 0))
    v, u = np.divmod(flat, width)
    z = depth.reshape(-1)[flat].astype(np.float64)
    x = (u - K[0, 2]) * z / K[0, 0]
    y = (v - K[1, 2]) * z / K[1, 1]
    return np.stack([x, y, z], axis=1), flat


def fit_plane(points: np.ndarray, rng: np.random.Generator, iterations: int = 200,
              tolerance: float = 0.005, sample: int = 4000) -> Plane | None:
    """RANSAC plane with most inliers within ``tolerance`` metres, refined by least squares
    on them; None for fewer than 3 points."""
    if len(points) < 3:
        return None
    subset = points[rng.choice(len(points), min(sample, len(points)), replace=False)]
    best, best_count = None, -1
    for _ in range(iterations):
        a, b, c = subset[rng.choice(len(subset), 3, replace=False)]
        normal = np.cross(b - a, c - a)
        norm = np.linalg.norm(normal)
        if norm < 1e-12:
            continue
        normal /= norm
        count = int((np.abs((subset - a) @ normal) < tolerance).sum())
        if count > best_count:
            best, best_count = (normal, -float(normal @ a)), count
    if best is None:
        return None
    normal, offset = best
    inliers = subset[np.abs(subset @ normal + offset) < tolerance]
    centre = inliers.mean(0)
    normal = np.linalg.svd(inliers - centre)[2][-1]
    offset = -float(normal @ centre)
    if offset < 0:  # the camera (origin) is on the positive side: height(0) = offset > 0
        normal, offset = -normal, -offset
    return Plane(normal, offset)


def foreground_mask(depth: np.ndarray, K: np.ndarray, min_height: float = 0.01,
                    seed: int = 0) -> np.ndarray:
    """``bool (H, W)``: pixels standing more than ``min_height`` metres above the dominant
    plane (all pixels with depth when no plane is found).

    Args:
        depth: ``(H, W)`` metres, 0 or NaN where unknown.
        K: ``(3, 3)`` intrinsics.
        min_height: Metres above the plane a pixel must stand.
        seed: Seed of the RANSAC samples.
    """
    points, flat = back_project(np.asarray(depth), np.asarray(K, np.float64))
    mask = np.zeros(depth.size, dtype=bool)
    plane = fit_plane(points, np.random.default_rng(seed))
    if plane is None:
        mask[flat] = True
    else:
        mask[flat[plane.height(points) > min_height]] = True
    return mask.reshape(depth.shape)


def frame_above_table(frame: Frame) -> np.ndarray:
    """:func:`foreground_mask` of a dataset frame's depth and intrinsics."""
    return foreground_mask(np.asarray(frame.depth()), frame.K)
