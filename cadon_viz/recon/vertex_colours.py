"""Per-vertex colours of a reconstruction from per-pixel images of the frames that see it.

Each vertex is projected into every frame; where it lands inside the image and
in front of nothing (its depth agrees with the frame's depth image there), the
frame's colour at that pixel is one vote. A vertex's colour is the mean of its
votes, as TSDF fusion averages a voxel's colour over the frames that see it.
Used to paint a mesh with descriptor colours (:mod:`cadon_viz.viz.descriptor_colours`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from cadon_viz.geometry import invert_transform

DEPTH_TOLERANCE = 0.012  # metres: about three 4 mm voxels, the TSDF's truncation
UNSEEN = 0.5  # grey for vertices no frame sees


@dataclass(frozen=True)
class View:
    """One frame as seen by :func:`fuse_vertex_colours`.

    Attributes:
        colours: ``(H, W, C)`` image to sample (uint8 or float).
        depth: ``(H, W)`` metres; 0 or non-finite where there is none.
        K: 3x3 intrinsics.
        T_world_camera: 4x4 camera-to-world pose.
    """

    colours: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    T_world_camera: np.ndarray


def visible_pixels(vertices: np.ndarray, view: View, tolerance: float = DEPTH_TOLERANCE
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which vertices ``view`` sees, and at which pixel.

    Returns:
        ``(seen, rows, cols)``: a ``bool (V,)`` mask and the integer pixel of each
        seen vertex (nearest pixel; depth agrees within ``tolerance``).
    """
    T_cw = invert_transform(np.asarray(view.T_world_camera, np.float64))
    p = np.asarray(vertices, np.float64) @ T_cw[:3, :3].T + T_cw[:3, 3]
    z = p[:, 2]
    K = np.asarray(view.K, np.float64)
    h, w = view.depth.shape
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * p[:, 0] / z + K[0, 2]
        v = K[1, 1] * p[:, 1] / z + K[1, 2]
    u = np.nan_to_num(u, nan=-1.0, posinf=-1.0, neginf=-1.0).clip(-1.0, w)
    v = np.nan_to_num(v, nan=-1.0, posinf=-1.0, neginf=-1.0).clip(-1.0, h)
    cols, rows = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
    inside = (z > 1e-6) & (cols >= 0) & (cols < w) & (rows >= 0) & (rows < h)
    seen = np.zeros(len(p), bool)
    idx = np.flatnonzero(inside)
    d = np.asarray(view.depth, np.float64)[rows[idx], cols[idx]]
    ok = np.isfinite(d) & (d > 0) & (np.abs(d - z[idx]) <= tolerance)
    seen[idx[ok]] = True
    return seen, rows[seen], cols[seen]


def fuse_vertex_colours(vertices: np.ndarray, views: Iterable[View],
                        tolerance: float = DEPTH_TOLERANCE) -> tuple[np.ndarray, np.ndarray]:
    """Mean colour of each vertex over the views that see it.

    Args:
        vertices: ``(V, 3)`` world points.
        views: Frames with the image to sample.
        tolerance: Largest depth disagreement (metres) that still counts as visible.

    Returns:
        ``(colours, votes)``: ``float (V, C)`` in the images' units scaled to [0, 1]
        for uint8 images (``UNSEEN`` grey where no view sees the vertex), and ``int (V,)``
        how many views saw each vertex.
    """
    vertices = np.asarray(vertices, np.float64)
    total: np.ndarray | None = None
    votes = np.zeros(len(vertices), np.int64)
    for view in views:
        image = np.asarray(view.colours)
        scale = 255.0 if image.dtype == np.uint8 else 1.0
        if total is None:
            total = np.zeros((len(vertices), image.shape[2]), np.float64)
        seen, rows, cols = visible_pixels(vertices, view, tolerance)
        total[seen] += image[rows, cols].astype(np.float64) / scale
        votes += seen
    if total is None:
        raise ValueError("no views to colour the vertices from")
    out = np.full_like(total, UNSEEN)
    hit = votes > 0
    out[hit] = total[hit] / votes[hit, None]
    return out, votes
