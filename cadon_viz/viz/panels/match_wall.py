"""Geometry of the Match panel's wall: the reconstruction thumbnail beside each target
row, where a grasp point lands on it, and wall poses as viser keyword arguments."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from viser.transforms import SO3

from cadon_viz.viz.cameras import matrix_to_wxyz

if TYPE_CHECKING:
    import viser

    from cadon_viz.recon.tsdf import Mesh

# The reconstruction beside each target row is tipped towards the viewer by 55 degrees.
TILT = SO3.from_x_radians(0.96).as_matrix()


@dataclass(frozen=True)
class ThumbnailPlacement:
    """Where :func:`add_thumbnail` put a reconstruction on the wall.

    Attributes:
        centre: Centre of the reconstruction's bounding box (world, metres).
        scale: Wall metres per world metre.
        offset: Where ``centre`` shows on the wall.
        low: Low corner of the bounding box (world).
        high: High corner of the bounding box (world).
    """

    centre: np.ndarray
    scale: float
    offset: np.ndarray
    low: np.ndarray
    high: np.ndarray


def display_points(points: np.ndarray, centre: np.ndarray, scale: float,
                   offset: np.ndarray) -> np.ndarray:
    """World points of a reconstruction placed, scaled and tilted in its wall cell."""
    return (np.asarray(points) - centre) @ TILT.T * scale + offset


def add_thumbnail(client: viser.ClientHandle, node: str, mesh: Mesh, centre,
                  size: float) -> ThumbnailPlacement:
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
    return ThumbnailPlacement((lo + hi) / 2, scale, offset, lo, hi)


def grasp_position(placement: ThumbnailPlacement, point: np.ndarray | None
                   ) -> tuple[float, float, float] | None:
    """Where a world point shows on the thumbnail; None without a point or outside the
    reconstruction (5% margin)."""
    lo, hi = placement.low, placement.high
    pad = 0.05 * (hi - lo)
    if point is None or (point < lo - pad).any() or (point > hi + pad).any():
        return None
    shown = display_points(point[None], placement.centre, placement.scale, placement.offset)
    return tuple(float(x) for x in shown[0])


def pose_kwargs(T: np.ndarray) -> dict:
    """``wxyz`` and ``position`` of a 4x4 pose, as viser's scene calls take them."""
    return {"wxyz": matrix_to_wxyz(T[:3, :3]), "position": tuple(T[:3, 3])}
