"""Geometry of the Match panel's wall: the reconstruction thumbnail beside each target
row, where a grasp point lands on it, and wall poses as viser keyword arguments."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import viser

    from cadon_viz.recon.tsdf import Mesh

# The reconstruction beside each target row is tipped towards the viewer by 55 degrees.
TILT = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(0.96), -np.sin(0.96)],
                 [0.0, np.sin(0.96), np.cos(0.96)]])
# (centre, scale, offset, low corner, high corner) of a thumbnail
ThumbFrame = tuple[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray]


def display_points(points: np.ndarray, centre: np.ndarray, scale: float,
                   offset: np.ndarray) -> np.ndarray:
    """World points of a reconstruction placed, scaled and tilted in its wall cell."""
    return (np.asarray(points) - centre) @ TILT.T * scale + offset


def add_thumbnail(client: viser.ClientHandle, node: str, mesh: Mesh, centre,
                  size: float) -> ThumbFrame:
    """Adds ``mesh`` (vertex colours) scaled into a ``size`` square around wall ``centre``
    and returns where it went (for :func:`grasp_position`)."""
    import trimesh

    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    scale = 0.9 * size / float(np.max(hi - lo))
    offset = np.array([centre[0], -0.3, centre[1]])
    verts = display_points(mesh.vertices, (lo + hi) / 2, scale, offset)
    colours = np.round(np.clip(mesh.colors, 0, 1) * 255).astype(np.uint8)
    tm = trimesh.Trimesh(verts, mesh.triangles, vertex_colors=colours, process=False)
    client.scene.add_mesh_trimesh(node, tm)
    return (lo + hi) / 2, scale, offset, lo, hi


def grasp_position(frame: ThumbFrame, point: np.ndarray | None
                   ) -> tuple[float, float, float] | None:
    """Where a world point shows on the thumbnail; None without a point or outside the
    reconstruction (5% margin)."""
    centre, scale, offset, lo, hi = frame
    pad = 0.05 * (hi - lo)
    if point is None or (point < lo - pad).any() or (point > hi + pad).any():
        return None
    return tuple(float(x) for x in display_points(point[None], centre, scale, offset)[0])


def pose_kwargs(T: np.ndarray) -> dict:
    """``wxyz`` and ``position`` of a 4x4 pose, as viser's scene calls take them."""
    from cadon_viz.viz.pure import matrix_to_wxyz

    return {"wxyz": matrix_to_wxyz(T[:3, :3]), "position": tuple(T[:3, 3])}
