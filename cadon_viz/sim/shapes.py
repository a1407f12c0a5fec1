"""Procedural triangle meshes (pure numpy): cans, books and mugs in canonical form.

Every template is built in *template units* and then mapped so its bounding
box is exactly ``[-1, 1]^3``; an instance is the template scaled per axis by
its half size. Canonical coordinates (object-frame point / half size) of the
same semantic point are therefore identical for every instance of a category.

Texture coordinates address an atlas given as pixel rectangles
``(x0, y0, x1, y1)`` in an image of size ``atlas`` (row 0 at the top); they are
stored in OBJ convention (v up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Rect = tuple[float, float, float, float]


@dataclass(frozen=True)
class Mesh:
    """Triangle mesh with per-vertex normals and texture coordinates.

    Attributes:
        vertices: ``(N, 3)`` positions.
        normals: ``(N, 3)`` unit normals.
        uvs: ``(N, 2)`` texture coordinates in [0, 1] (OBJ convention, v up).
        faces: ``(M, 3)`` vertex indices, counter-clockwise seen from outside.
    """

    vertices: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray
    faces: np.ndarray

    def scaled(self, scale: np.ndarray) -> Mesh:
        """Per-axis scaling (normals transformed by the inverse transpose)."""
        scale = np.asarray(scale, dtype=np.float64)
        n = self.normals / scale[None, :]
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        return Mesh(self.vertices * scale[None, :], n, self.uvs, self.faces)

    def mapped(self, offset: np.ndarray, scale: np.ndarray) -> Mesh:
        """``(v - offset) * scale`` per axis."""
        moved = Mesh(self.vertices - np.asarray(offset)[None, :], self.normals, self.uvs,
                     self.faces)
        return moved.scaled(scale)


def _uv(rect: Rect, atlas: tuple[int, int], s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Atlas texture coordinates of relative positions ``s`` (across) and ``t`` (down)."""
    x0, y0, x1, y1 = rect
    width, height = atlas
    x = (x0 + s * (x1 - x0)) / width
    y = (y0 + t * (y1 - y0)) / height
    return np.stack([x, 1.0 - y], axis=-1)


def _grid_faces(rows: int, cols: int) -> np.ndarray:
    """Two triangles per cell of a ``rows x cols`` vertex grid (row-major)."""
    r, c = np.meshgrid(np.arange(rows - 1), np.arange(cols - 1), indexing="ij")
    a = (r * cols + c).reshape(-1)
    b, d, e = a + 1, a + cols, a + cols + 1
    return np.concatenate([np.stack([a, b, d], 1), np.stack([b, e, d], 1)])


def _orient(vertices: np.ndarray, normals: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Flips triangles whose winding disagrees with their vertex normals."""
    p = vertices[faces]
    geometric = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    flip = np.einsum("ij,ij->i", geometric, normals[faces].sum(axis=1)) < 0
    out = faces.copy()
    out[flip] = faces[flip][:, ::-1]
    return out


def merge(parts: list[Mesh]) -> Mesh:
    vertices, normals, uvs, faces, base = [], [], [], [], 0
    for part in parts:
        vertices.append(part.vertices)
        normals.append(part.normals)
        uvs.append(part.uvs)
        faces.append(part.faces + base)
        base += len(part.vertices)
    v, n = np.concatenate(vertices), np.concatenate(normals)
    f = _orient(v, n, np.concatenate(faces))
    return Mesh(v, n, np.concatenate(uvs), f)


def revolve(
    r: tuple[float, float],
    z: tuple[float, float],
    normal_rz: tuple[float, float],
    rect: Rect,
    atlas: tuple[int, int],
    segments: int = 48,
    planar: bool = False,
) -> Mesh:
    """Surface of revolution about z of the segment ``(r0, z0) -> (r1, z1)``.

    Angle 0 (+x, the object's front) maps to the middle of the texture rect;
    the seam is at -x. With ``planar`` the rect is mapped onto the xy plane
    instead (for caps: ``x`` right, ``y`` up in the image).
    """
    angle = np.linspace(-np.pi, np.pi, segments + 1)
    t = np.array([0.0, 1.0])
    radius = np.array(r)[:, None] * np.ones_like(angle)[None, :]
    height = np.array(z)[:, None] * np.ones_like(angle)[None, :]
    x, y = radius * np.cos(angle)[None, :], radius * np.sin(angle)[None, :]
    vertices = np.stack([x, y, height], axis=-1).reshape(-1, 3)
    nr, nz = normal_rz
    normals = np.stack(
        [nr * np.cos(angle), nr * np.sin(angle), np.full_like(angle, nz)], axis=-1
    )
    normals = np.tile(normals / np.linalg.norm([nr, nz]), (2, 1))
    if planar:
        rmax = max(abs(r[0]), abs(r[1]))
        s = 0.5 + 0.5 * vertices[:, 0] / rmax
        tt = 0.5 - 0.5 * vertices[:, 1] / rmax
        uvs = _uv(rect, atlas, s, tt)
    else:
        s = np.tile((angle + np.pi) / (2 * np.pi), 2)
        uvs = _uv(rect, atlas, s, np.repeat(t, len(angle)))
    return Mesh(vertices, normals, uvs, _grid_faces(2, len(angle)))


def quad(corners: np.ndarray, normal: np.ndarray, rect: Rect, atlas: tuple[int, int]) -> Mesh:
    """A planar quad; corners in order top-left, top-right, bottom-left, bottom-right
    of the texture rect."""
    uvs = _uv(rect, atlas, np.array([0.0, 1.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0, 1.0]))
    normals = np.tile(np.asarray(normal, dtype=np.float64), (4, 1))
    return Mesh(np.asarray(corners, dtype=np.float64), normals, uvs, _grid_faces(2, 2))


def normalise(mesh: Mesh, points: np.ndarray | None = None) -> tuple[Mesh, np.ndarray | None]:
    """Maps ``mesh`` (and optional template ``points``) so its bounding box is [-1, 1]^3."""
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    centre, half = (lo + hi) / 2.0, (hi - lo) / 2.0
    mapped = mesh.mapped(centre, 1.0 / half)
    pts = None if points is None else (np.asarray(points) - centre) / half
    return mapped, pts


# --------------------------------------------------------------------------- cans

CAN_ATLAS = (512, 768)
CAN_LABEL: Rect = (0, 0, 512, 512)
CAN_TOP: Rect = (0, 512, 256, 768)
CAN_BOTTOM: Rect = (256, 512, 512, 768)
CAN_LID_DEPTH = 0.06  # lid recess in half-heights


def can_template() -> Mesh:
    """Cylinder of radius 1 and height 2 with a rolled rim and a recessed lid."""
    a, lid = CAN_ATLAS, 1.0 - CAN_LID_DEPTH
    return normalise(merge([
        revolve((1.0, 1.0), (-0.94, 0.94), (1, 0), CAN_LABEL, a),
        revolve((1.0, 0.96), (0.94, 1.0), (1, 1), CAN_TOP, a, planar=True),
        revolve((0.96, 0.92), (1.0, 1.0), (0, 1), CAN_TOP, a, planar=True),
        revolve((0.92, 0.9), (1.0, lid), (-1, 0.3), CAN_TOP, a, planar=True),
        revolve((0.0, 0.9), (lid, lid), (0, 1), CAN_TOP, a, planar=True),
        revolve((1.0, 0.94), (-0.94, -1.0), (1, -1), CAN_BOTTOM, a, planar=True),
        revolve((0.94, 0.0), (-1.0, -1.0), (0, -1), CAN_BOTTOM, a, planar=True),
    ]))[0]


# --------------------------------------------------------------------------- books

BOOK_ATLAS = (1024, 512)
BOOK_FRONT: Rect = (0, 0, 320, 448)
BOOK_BACK: Rect = (320, 0, 640, 448)
BOOK_SPINE: Rect = (640, 0, 704, 448)
BOOK_FORE: Rect = (704, 0, 768, 448)
BOOK_HEAD: Rect = (0, 448, 320, 512)
BOOK_TAIL: Rect = (320, 448, 640, 512)


def book_template() -> Mesh:
    """Box [-1, 1]^3: spine at -x, fore-edge at +x, head at +y, front cover at +z."""
    a = BOOK_ATLAS

    def c(*pts):
        return np.array(pts, dtype=np.float64)

    return normalise(merge([
        # front cover seen from +z: top-left is (spine, head)
        quad(c((-1, 1, 1), (1, 1, 1), (-1, -1, 1), (1, -1, 1)), (0, 0, 1), BOOK_FRONT, a),
        # back cover seen from -z: top-left is (fore-edge, head)
        quad(c((1, 1, -1), (-1, 1, -1), (1, -1, -1), (-1, -1, -1)), (0, 0, -1), BOOK_BACK, a),
        # spine seen from -x: text runs head to tail, left edge at the back cover
        quad(c((-1, 1, -1), (-1, 1, 1), (-1, -1, -1), (-1, -1, 1)), (-1, 0, 0), BOOK_SPINE, a),
        quad(c((1, 1, 1), (1, 1, -1), (1, -1, 1), (1, -1, -1)), (1, 0, 0), BOOK_FORE, a),
        # head and tail: the rect's rows run from the back cover to the front cover
        quad(c((-1, 1, -1), (1, 1, -1), (-1, 1, 1), (1, 1, 1)), (0, 1, 0), BOOK_HEAD, a),
        quad(c((-1, -1, -1), (1, -1, -1), (-1, -1, 1), (1, -1, 1)), (0, -1, 0), BOOK_TAIL, a),
    ]))[0]


# --------------------------------------------------------------------------- mugs

MUG_ATLAS = (512, 512)
MUG_OUTER: Rect = (0, 0, 512, 256)
MUG_INNER: Rect = (0, 256, 256, 384)
MUG_INNER_BOTTOM: Rect = (256, 256, 384, 384)
MUG_BOTTOM: Rect = (384, 256, 512, 384)
MUG_HANDLE: Rect = (0, 384, 256, 512)
MUG_RIM: Rect = (256, 384, 512, 512)
# Handle: a tube of radius _TUBE along an arc of radius _ARC centred at (_HX, 0, _HZ).
_ARC, _TUBE, _HX, _HZ, _ARC_DEG = 0.55, 0.13, 0.85, 0.05, 78.0
_MUG_INNER_FLOOR = -0.8


def _handle(atlas: tuple[int, int], arc_steps: int = 24, ring_steps: int = 14) -> Mesh:
    theta = np.deg2rad(np.linspace(-_ARC_DEG, _ARC_DEG, arc_steps + 1))
    phi = np.linspace(0.0, 2 * np.pi, ring_steps + 1)
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    radial = np.stack([np.cos(th), np.zeros_like(th), np.sin(th)], axis=-1)
    side = np.array([0.0, 1.0, 0.0])
    normals = np.cos(ph)[..., None] * radial + np.sin(ph)[..., None] * side
    centre = np.stack([_HX + _ARC * np.cos(th), np.zeros_like(th), _HZ + _ARC * np.sin(th)], -1)
    vertices = centre + _TUBE * normals
    s = ph.reshape(-1) / (2 * np.pi)
    t = (th.reshape(-1) - theta[0]) / (theta[-1] - theta[0])
    return Mesh(vertices.reshape(-1, 3), normals.reshape(-1, 3), _uv(MUG_HANDLE, atlas, s, t),
                _grid_faces(arc_steps + 1, ring_steps + 1))


def _mug_raw() -> Mesh:
    a, floor = MUG_ATLAS, _MUG_INNER_FLOOR
    return merge([
        revolve((1.0, 1.0), (1.0, -0.96), (1, 0), MUG_OUTER, a),
        revolve((0.9, 1.0), (1.0, 1.0), (0, 1), MUG_RIM, a),
        revolve((0.9, 0.9), (1.0, floor), (-1, 0), MUG_INNER, a),
        revolve((0.9, 0.0), (floor, floor), (0, 1), MUG_INNER_BOTTOM, a, planar=True),
        revolve((1.0, 0.96), (-0.96, -1.0), (1, -1), MUG_BOTTOM, a, planar=True),
        revolve((0.96, 0.0), (-1.0, -1.0), (0, -1), MUG_BOTTOM, a, planar=True),
        _handle(a),
    ])


def _handle_point(theta_deg: float) -> np.ndarray:
    th = np.deg2rad(theta_deg)
    d = np.array([np.cos(th), 0.0, np.sin(th)])
    return np.array([_HX, 0.0, _HZ]) + (_ARC + _TUBE) * d


def mug_template() -> tuple[Mesh, dict[str, np.ndarray]]:
    """Open mug (body radius 1, height 2) with a handle on +x, and its keypoints.

    The front of the mug faces -y (seen from there the handle is on the right).
    Returns the normalised mesh and the canonical keypoints.
    """
    names = {
        "handle_top": _handle_point(62.0),
        "handle_bottom": _handle_point(-62.0),
        "handle_outer": _handle_point(0.0),
        "rim_opposite_handle": np.array([-1.0, 0.0, 1.0]),
        "rim_handle_side": np.array([1.0, 0.0, 1.0]),
        "rim_front": np.array([0.0, -1.0, 1.0]),
        "rim_back": np.array([0.0, 1.0, 1.0]),
        "inside_bottom": np.array([0.0, 0.0, _MUG_INNER_FLOOR]),
        "bottom_center": np.array([0.0, 0.0, -1.0]),
    }
    mesh, pts = normalise(_mug_raw(), np.stack(list(names.values())))
    return mesh, dict(zip(names, pts, strict=True))


def mug_half_size(radius: float, height: float) -> np.ndarray:
    """Half bounding-box size (metres) of a mug of body ``radius`` and ``height``."""
    return np.array([radius * (1.0 + _HX + _ARC + _TUBE) / 2.0, radius, height / 2.0])
