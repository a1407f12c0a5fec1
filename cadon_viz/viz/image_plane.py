"""Image planes in the world: where a picture hangs, and which pixel a click ray hits.

Image planes follow viser's scene images: a plane of ``render_width x
render_height`` metres centred on its node, local x to the right, local y
down the image, the image seen un-mirrored when looking along local +z (the
OpenCV camera convention). Pixel centres sit at integer ``(u, v)`` as in
:mod:`cadon_viz.geometry`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ImagePlane:
    """Where a ``width x height`` image is drawn in the world.

    Attributes:
        width: Image width in pixels.
        height: Image height in pixels.
        render_width: Plane width in metres (its height follows the aspect).
        T_world_plane: 4x4 pose of the plane's centre (x right, y down, z away).
    """

    width: int
    height: int
    render_width: float
    T_world_plane: np.ndarray

    @property
    def render_height(self) -> float:
        return self.render_width * self.height / self.width

    @property
    def metres_per_pixel(self) -> float:
        return self.render_width / self.width


def ray_to_uv(
    plane: ImagePlane, origin: np.ndarray, direction: np.ndarray
) -> tuple[float, float] | None:
    """Continuous pixel coordinates ``(u, v)`` where a world ray meets an image plane.

    Returns None when the ray is parallel to the plane or the plane is behind
    the ray's origin. The result may lie outside the image; see :func:`ray_to_pixel`.
    """
    R = plane.T_world_plane[:3, :3]
    t = plane.T_world_plane[:3, 3]
    o = R.T @ (np.asarray(origin, np.float64) - t)
    d = R.T @ np.asarray(direction, np.float64)
    if abs(d[2]) < 1e-12:
        return None
    s = -o[2] / d[2]
    if s < 0:
        return None
    p = o + s * d
    u = (p[0] + plane.render_width / 2) / plane.metres_per_pixel - 0.5
    v = (p[1] + plane.render_height / 2) / plane.metres_per_pixel - 0.5
    return float(u), float(v)


def ray_to_pixel(
    plane: ImagePlane, origin: np.ndarray, direction: np.ndarray
) -> tuple[int, int] | None:
    """The pixel ``(col, row)`` a click ray hits on an image plane, None if it misses."""
    uv = ray_to_uv(plane, origin, direction)
    if uv is None:
        return None
    col, row = int(np.floor(uv[0] + 0.5)), int(np.floor(uv[1] + 0.5))
    if not (0 <= col < plane.width and 0 <= row < plane.height):
        return None
    return col, row


def uv_to_world(plane: ImagePlane, u: float, v: float, lift: float = 0.0) -> np.ndarray:
    """World point of pixel ``(u, v)`` on the plane, ``lift`` metres towards the viewer."""
    x = (u + 0.5) * plane.metres_per_pixel - plane.render_width / 2
    y = (v + 0.5) * plane.metres_per_pixel - plane.render_height / 2
    local = np.array([x, y, -lift, 1.0])
    return (plane.T_world_plane @ local)[:3]


def wall_pose(x: float, z: float, y: float = 0.0) -> np.ndarray:
    """Pose of a plane on the vertical wall ``y = const`` facing a viewer at ``-y``.

    Local x is world +x, local y (image down) is world -z, so a camera at
    ``(x, y - dist, z)`` looking along +y with +z up sees the image upright.
    """
    T = np.eye(4)
    T[:3, 0] = (1.0, 0.0, 0.0)
    T[:3, 1] = (0.0, 0.0, -1.0)
    T[:3, 2] = (0.0, 1.0, 0.0)
    T[:3, 3] = (x, y, z)
    return T
