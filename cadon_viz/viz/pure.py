"""Pure geometry and colour helpers of the app: no viser, no I/O.

Image planes follow viser's scene images: a plane of ``render_width x
render_height`` metres centred on its node, local x to the right, local y
down the image, the image seen un-mirrored when looking along local +z (the
OpenCV camera convention). Pixel centres sit at integer ``(u, v)`` as in
:mod:`cadon_viz.geometry`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

# --------------------------------------------------------------------------- image planes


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


# --------------------------------------------------------------------------- rotations


def matrix_to_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` of a 3x3 rotation (Shepperd's method)."""
    R = np.asarray(R, np.float64)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.asarray(q)
    q = q / np.linalg.norm(q)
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


# --------------------------------------------------------------------------- colour


@lru_cache(maxsize=8)
def colormap_lut(name: str = "inferno", n: int = 256) -> np.ndarray:
    """``(n, 3) uint8`` samples of a matplotlib colour map, low to high."""
    from matplotlib import colormaps

    values = colormaps[name](np.linspace(0.0, 1.0, n))[:, :3]
    lut = np.round(values * 255).astype(np.uint8)
    lut.setflags(write=False)
    return lut


@lru_cache(maxsize=32)
def kernel_lut(kernel: float, n: int = 1024, name: str = "inferno") -> tuple[np.ndarray, float]:
    """Lookup table from descriptor distance to the colour of ``exp(-d / kernel)``.

    Returns:
        ``(lut, d_max)``: entry ``i`` colours the distance ``i / (n - 1) * d_max``;
        distances beyond ``d_max`` (where the heat is below 1/1000) take the last entry.
    """
    if kernel <= 0:
        raise ValueError(f"kernel must be positive, got {kernel}")
    d_max = kernel * np.log(1000.0)
    d = np.linspace(0.0, d_max, n)
    heat = np.exp(-d / kernel)
    cmap = colormap_lut(name, 256)
    lut = cmap[np.clip(np.round(heat * 255), 0, 255).astype(np.intp)]
    lut.setflags(write=False)
    return lut, float(d_max)


def heat_colours(distance: np.ndarray, kernel: float) -> np.ndarray:
    """``uint8 (H, W, 3)`` colours of ``exp(-distance / kernel)`` through a lookup table."""
    lut, d_max = kernel_lut(float(kernel))
    n = lut.shape[0]
    idx = np.multiply(distance, (n - 1) / d_max, dtype=np.float32)
    np.clip(idx, 0, n - 1, out=idx)
    return lut.take(idx.astype(np.int32), axis=0)  # take: 5x faster than lut[idx] here


def blend(image: np.ndarray, overlay: np.ndarray, alpha: float) -> np.ndarray:
    """``(1 - alpha) * image + alpha * overlay`` for uint8 images."""
    import cv2

    return cv2.addWeighted(
        np.ascontiguousarray(image), 1.0 - alpha, np.ascontiguousarray(overlay), alpha, 0.0
    )


def draw_marker(image: np.ndarray, col: int, row: int, colour=(0, 255, 0)) -> np.ndarray:
    """A copy of ``image`` with a crosshair at pixel ``(col, row)``."""
    import cv2

    out = np.array(image, copy=True)
    size = max(7, image.shape[1] // 40)
    cv2.drawMarker(out, (int(col), int(row)), colour, cv2.MARKER_CROSS, size, 2)
    return out


def label_colours(labels: list[str] | np.ndarray) -> tuple[np.ndarray, list[str]]:
    """A distinct ``uint8`` colour per distinct label; returns ``(colours (N, 3), names)``."""
    names = sorted({str(x) for x in labels})
    cmap = colormap_lut("tab10", 10) if len(names) <= 10 else colormap_lut("tab20", 20)
    table = {name: cmap[i % len(cmap)] for i, name in enumerate(names)}
    if not len(labels):
        return np.zeros((0, 3), np.uint8), names
    return np.stack([table[str(x)] for x in labels]).astype(np.uint8), names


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


def jpeg_base64(image: np.ndarray, quality: int = 80) -> str:
    """An RGB ``uint8`` image as base64 JPEG text (for a data URL)."""
    import base64

    import cv2

    ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2BGR),
                            [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError("could not encode the picture as JPEG")
    return base64.b64encode(jpeg.tobytes()).decode("ascii")


def picture_style(css_class: str, base_jpeg: str) -> str:
    """A ``<style>`` that gives elements of ``css_class`` the target picture as their
    background: sent once per selection, so that a click's HTML need not carry it."""
    return (f"<style>.{css_class}{{background-image:url(data:image/jpeg;base64,{base_jpeg});"
            "background-size:100% 100%}</style>")


def picture_html(caption: str, css_class: str, size: tuple[int, int],
                 heat_jpeg: str | None = None, alpha: float = 0.6,
                 marker: tuple[int, int] | None = None,
                 colour: tuple[int, int, int] = (0, 255, 0)) -> str:
    """One match picture as an HTML ``<figure>``: the target, optionally the heatmap
    stretched over it at opacity ``alpha`` and a crosshair at ``marker``.

    The browser does the blending and the scaling. The target comes from a
    :func:`picture_style` class sent once per selection, so a click sends and encodes
    only the small heatmap. New HTML also shows in a single update, where viser's GUI
    image needs a second render to make its blob URL: one software-rendered frame less
    per click.

    Args:
        caption: Text above the picture (escaped); also the figure's ``data-caption``.
        css_class: The :func:`picture_style` class of the target.
        size: ``(width, height)`` of the target in pixels.
        heat_jpeg: :func:`jpeg_base64` of the heatmap colours, any resolution.
        alpha: Heatmap opacity (the same blend as :func:`blend`).
        marker: Pixel ``(u, v)`` of the match.
        colour: Crosshair colour.
    """
    import html

    w, h = size
    text = html.escape(caption)
    fill = "position:absolute;left:0;top:0;width:100%;height:100%"
    layers = []
    if heat_jpeg is not None:
        layers.append(f'<img data-match="heat" alt="" style="{fill};opacity:{alpha:.3f}" '
                      f'src="data:image/jpeg;base64,{heat_jpeg}">')
    if marker is not None:
        u, v = marker[0] + 0.5, marker[1] + 0.5  # pixel centres
        r = max(7, w // 40) / 2
        stroke = "rgb({},{},{})".format(*colour)
        layers.append(
            f'<svg viewBox="0 0 {w} {h}" preserveAspectRatio="none" style="{fill}">'
            f'<g stroke="{stroke}" stroke-width="2"><line x1="{u - r:.1f}" y1="{v:.1f}" '
            f'x2="{u + r:.1f}" y2="{v:.1f}"/><line x1="{u:.1f}" y1="{v - r:.1f}" '
            f'x2="{u:.1f}" y2="{v + r:.1f}"/></g></svg>')
    return (f'<figure data-caption="{text}" style="margin:0 0 0.5em 0">'
            f'<figcaption style="font-size:0.85em">{text}</figcaption>'
            f'<div class="{css_class}" role="img" aria-label="{text}" '
            f'style="position:relative;width:100%;aspect-ratio:{w}/{h}">{"".join(layers)}'
            '</div></figure>')
