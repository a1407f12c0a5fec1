"""Object sets: the procedural catalogue shipped with the project, user mesh folders,
and pybullet_data distractors.

An object is materialised as ``<cache>/<name>/<name>.obj`` (+ ``.mtl`` + texture
PNG) for pybullet. Its *object frame* is centred on its bounding box; its
canonical coordinates are object-frame points divided by the half size.

User object sets are folders laid out like YCB (``<object>/textured.obj`` with its
``.mtl`` and texture) plus a categories yaml::

    categories:                 # required: category -> object folder names
      can: [master_chef_can, tomato_soup_can]
      box: [cracker_box, sugar_box]
    distractors: [mug, bowl]    # optional: folders used as clutter
    keypoints:                  # optional: category -> name -> canonical [x, y, z]
      can: {lid_center: [0, 0, 1], bottom_center: [0, 0, -1]}
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from cadon_viz.data.errors import DatasetError
from cadon_viz.data.files import read_yaml
from cadon_viz.sim import shapes, textures
from cadon_viz.sim.maths import rot_x, rot_y

_I = np.eye(3)
_UPRIGHT_OR_SIDE = ((_I, 0.7), (rot_x(np.pi / 2), 0.3))
DEFAULT_KEYPOINTS = {"top_center": (0.0, 0.0, 1.0), "bottom_center": (0.0, 0.0, -1.0)}


@dataclass(frozen=True, eq=False)
class Category:
    """A category: its semantic keypoints and how its objects may rest on a table.

    Attributes:
        name: Category name (``can``, ``book``, ...).
        keypoints: Keypoint name -> canonical coordinates in [-1, 1]^3.
        rest_poses: ``(rotation, weight)`` pairs sampled for resting poses.
    """

    name: str
    keypoints: dict[str, tuple[float, float, float]]
    rest_poses: tuple[tuple[np.ndarray, float], ...] = _UPRIGHT_OR_SIDE


@dataclass(frozen=True, eq=False)
class ObjectAsset:
    """One instance class ready for pybullet.

    Attributes:
        name: Instance class name (``can_01``, ``master_chef_can``).
        category: Category name; ``None`` for distractors.
        mesh_file: OBJ file (procedural or user) or URDF (pybullet_data distractors).
        half_size: Half bounding-box extents (metres) in the object frame.
        vertices: Object-frame vertices (subsampled), used to rest the object on the table.
        origin: Position of the object frame in the mesh file's frame (bbox centre).
        scale: Uniform scale applied when loading a URDF.
        specular: Specular strength for the renderer.
    """

    name: str
    category: str | None
    mesh_file: Path
    half_size: np.ndarray
    vertices: np.ndarray
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    scale: float = 1.0
    specular: float = 0.2

    @property
    def is_urdf(self) -> bool:
        return self.mesh_file.suffix == ".urdf"


@dataclass(frozen=True, eq=False)
class ObjectSet:
    """Categories, their instance classes and the distractors of a dataset."""

    categories: dict[str, Category]
    objects: tuple[ObjectAsset, ...]
    distractors: tuple[ObjectAsset, ...] = ()

    def by_category(self) -> dict[str, list[ObjectAsset]]:
        out: dict[str, list[ObjectAsset]] = {c: [] for c in self.categories}
        for o in self.objects:
            out[o.category].append(o)
        return out


# --------------------------------------------------------------------------- OBJ files


def write_obj(mesh: shapes.Mesh, texture: np.ndarray, folder: Path, name: str) -> Path:
    """Writes ``name.obj`` + ``name.mtl`` + ``name.png`` into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(folder / f"{name}.png"), cv2.cvtColor(texture, cv2.COLOR_RGB2BGR))
    (folder / f"{name}.mtl").write_text(
        f"newmtl {name}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nmap_Kd {name}.png\n"
    )
    lines = [f"mtllib {name}.mtl", f"o {name}"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in mesh.vertices]
    lines += [f"vt {u:.6f} {v:.6f}" for u, v in mesh.uvs]
    lines += [f"vn {x:.5f} {y:.5f} {z:.5f}" for x, y, z in mesh.normals]
    lines.append(f"usemtl {name}")
    lines += [f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}" for a, b, c in mesh.faces + 1]
    path = folder / f"{name}.obj"
    path.write_text("\n".join(lines) + "\n")
    return path


def read_obj_vertices(path: Path) -> np.ndarray:
    """``(N, 3)`` vertex positions of an OBJ file.

    Raises:
        DatasetError: naming the file when it is unreadable or has no vertices.
    """
    try:
        text = Path(path).read_text(errors="replace")
    except OSError as e:
        raise DatasetError(path, f"cannot read mesh: {e.strerror}") from None
    rows = [line.split()[1:4] for line in text.splitlines() if line.startswith("v ")]
    try:
        vertices = np.array(rows, dtype=np.float64)
    except ValueError:
        raise DatasetError(path, "malformed vertex line in OBJ file") from None
    if vertices.ndim != 2 or len(vertices) < 4:
        raise DatasetError(path, "OBJ file has fewer than 4 vertices")
    return vertices


def _subsample(vertices: np.ndarray, limit: int = 4000) -> np.ndarray:
    step = max(1, len(vertices) // limit)
    return vertices[::step]


# --------------------------------------------------------------------------- procedural

CAN = Category(
    "can",
    {
        "top_rim_front": (1.0, 0.0, 1.0),
        "top_rim_back": (-1.0, 0.0, 1.0),
        "lid_center": (0.0, 0.0, 1.0 - shapes.CAN_LID_DEPTH),
        "bottom_rim_front": (1.0, 0.0, -1.0),
        "bottom_center": (0.0, 0.0, -1.0),
        "label_front": (1.0, 0.0, 0.0),
        "label_back": (-1.0, 0.0, 0.0),
        "label_left": (0.0, 1.0, 0.0),
    },
    ((_I, 0.6), (rot_x(np.pi / 2), 0.3), (rot_x(np.pi), 0.1)),
)
BOOK = Category(
    "book",
    {
        "top_front_left_corner": (-1.0, 1.0, 1.0),
        "top_front_right_corner": (1.0, 1.0, 1.0),
        "bottom_front_left_corner": (-1.0, -1.0, 1.0),
        "bottom_front_right_corner": (1.0, -1.0, 1.0),
        "top_back_left_corner": (-1.0, 1.0, -1.0),
        "bottom_back_left_corner": (-1.0, -1.0, -1.0),
        "spine_middle": (-1.0, 0.0, 0.0),
        "cover_center": (0.0, 0.0, 1.0),
        "back_center": (0.0, 0.0, -1.0),
        "fore_edge_middle": (1.0, 0.0, 0.0),
    },
    ((_I, 0.45), (rot_x(np.pi), 0.15), (rot_x(np.pi / 2), 0.15), (rot_y(-np.pi / 2), 0.15),
     (rot_y(np.pi / 2), 0.1)),
)
_MUG_MESH, _MUG_KEYPOINTS = shapes.mug_template()
MUG = Category(
    "mug",
    {k: tuple(float(x) for x in v) for k, v in _MUG_KEYPOINTS.items()},
    ((_I, 0.7), (rot_x(np.pi / 2), 0.2), (rot_x(np.pi), 0.1)),
)

# name, brand, base, accent, ink, radius, height
_CANS = [
    ("can_01", "TOMATO", (196, 28, 30), (245, 240, 230), (40, 20, 20), 0.033, 0.100),
    ("can_02", "COLA", (20, 60, 160), (230, 230, 235), (250, 210, 40), 0.033, 0.122),
    ("can_03", "VOLT", (28, 28, 30), (120, 220, 40), (245, 245, 245), 0.027, 0.160),
    ("can_04", "TUNA", (240, 200, 40), (30, 90, 170), (30, 30, 40), 0.043, 0.048),
    ("can_05", "PEAS", (60, 140, 50), (250, 245, 200), (250, 250, 250), 0.038, 0.112),
]
# name, title, author, cover, accent, ink, width (x), height (y), thickness (z)
_BOOKS = [
    ("book_01", "DEEP NETS", "A. TURING", (25, 40, 95), (220, 180, 60), (25, 40, 95),
     0.15, 0.23, 0.035),
    ("book_02", "GARDEN TALES", "M. ROSE", (40, 120, 60), (245, 235, 200), (40, 70, 40),
     0.13, 0.20, 0.022),
    ("book_03", "ROBOT DREAMS", "K. CAPEK", (170, 30, 40), (250, 250, 250), (120, 20, 30),
     0.17, 0.24, 0.050),
    ("book_04", "SHORT POEMS", "E. DICKINSON", (235, 225, 195), (60, 60, 70), (235, 225, 195),
     0.11, 0.17, 0.016),
    ("book_05", "STAR MAPS", "C. SAGAN", (20, 20, 30), (240, 170, 40), (230, 230, 240),
     0.19, 0.26, 0.030),
]
# name, body, accent, inner, pattern, radius, height
_MUGS = [
    ("mug_01", (245, 245, 240), (30, 80, 180), (245, 245, 240), "band", 0.040, 0.095),
    ("mug_02", (190, 30, 40), (250, 250, 250), (245, 245, 240), "dots", 0.042, 0.090),
    ("mug_03", (240, 200, 40), (250, 250, 250), (250, 250, 250), "stripes", 0.036, 0.110),
    ("mug_04", (200, 200, 205), (20, 130, 130), (240, 240, 235), "dipped", 0.046, 0.082),
    ("mug_05", (30, 110, 70), (245, 245, 240), (245, 245, 240), "band", 0.039, 0.100),
]
PROCEDURAL_NAMES = {
    "can": [c[0] for c in _CANS],
    "book": [b[0] for b in _BOOKS],
    "mug": [m[0] for m in _MUGS],
}


def _asset(name, category, mesh, texture, half, cache, specular) -> ObjectAsset:
    instance = mesh.scaled(half)
    path = write_obj(instance, texture, Path(cache) / name, name)
    return ObjectAsset(name, category, path, half, instance.vertices, specular=specular)


def procedural_set(cache: Path, categories: tuple[str, ...] = ("can", "book", "mug"),
                   per_category: int = 4, distractors: bool = True) -> ObjectSet:
    """The shipped procedural objects (up to 5 instance classes per category).

    Args:
        cache: Folder receiving the generated OBJ/MTL/PNG files.
        categories: Which of ``can``, ``book``, ``mug``.
        per_category: Instance classes per category (1..5).
        distractors: Include the pybullet_data distractors.
    """
    unknown = set(categories) - set(PROCEDURAL_NAMES)
    if unknown:
        raise ValueError(f"unknown procedural categories {sorted(unknown)}; "
                         f"choose from {sorted(PROCEDURAL_NAMES)}")
    if not 1 <= per_category <= len(_CANS):
        raise ValueError(f"per_category must be 1..{len(_CANS)}, got {per_category}")
    objects = []
    if "can" in categories:
        template = shapes.can_template()
        for i, (name, brand, base, acc, ink, r, h) in enumerate(_CANS[:per_category]):
            tex = textures.can_texture(brand, base, acc, ink, seed=100 + i)
            objects.append(_asset(name, "can", template, tex, np.array([r, r, h / 2]), cache,
                                  0.6))
    if "book" in categories:
        template = shapes.book_template()
        for i, (name, title, author, cover, acc, ink, w, h, t) in enumerate(
            _BOOKS[:per_category]
        ):
            tex = textures.book_texture(title, author, cover, acc, ink, seed=200 + i)
            objects.append(_asset(name, "book", template, tex, np.array([w, h, t]) / 2, cache,
                                  0.05))
    if "mug" in categories:
        for i, (name, body, acc, inner, pattern, r, h) in enumerate(_MUGS[:per_category]):
            tex = textures.mug_texture(body, acc, inner, pattern, seed=300 + i)
            objects.append(_asset(name, "mug", _MUG_MESH, tex, shapes.mug_half_size(r, h),
                                  cache, 0.4))
    cats = {c.name: c for c in (CAN, BOOK, MUG) if c.name in categories}
    return ObjectSet(cats, tuple(objects), pybullet_distractors() if distractors else ())


def pybullet_distractors() -> tuple[ObjectAsset, ...]:
    """Clutter from pybullet_data: a duck, a teddy bear, a lego brick, a soccer ball."""
    import pybullet_data

    root = Path(pybullet_data.getDataPath())
    specs = [("duck", "duck_vhacd.urdf", 1.0), ("teddy", "teddy_vhacd.urdf", 1.0),
             ("lego", "lego/lego.urdf", 1.6), ("ball", "soccerball.urdf", 0.07)]
    return tuple(
        ObjectAsset(name, None, root / f, np.zeros(3), np.zeros((0, 3)), scale=s)
        for name, f, s in specs
    )


# --------------------------------------------------------------------------- user sets


def _mesh_asset(folder: Path, category: str | None) -> ObjectAsset:
    obj = folder / "textured.obj"
    if not obj.is_file():
        raise DatasetError(obj, "object folder has no textured.obj")
    vertices = read_obj_vertices(obj)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    if np.any(half <= 1e-6):
        raise DatasetError(obj, "mesh is flat (zero extent along an axis)")
    return ObjectAsset(folder.name, category, obj, half, _subsample(vertices - centre),
                       origin=centre, specular=0.1)


def _name_list(value, path: Path, where: str) -> list[str]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise DatasetError(path, f"{where} must be a list of object folder names")
    return value


def mesh_set(meshes: Path, categories_file: Path) -> ObjectSet:
    """Reads a user object set (see the module docstring for the yaml format).

    Raises:
        DatasetError: naming the folder or yaml file at fault.
    """
    meshes, categories_file = Path(meshes), Path(categories_file)
    if not meshes.is_dir():
        raise DatasetError(meshes, "mesh folder does not exist")
    spec = read_yaml(categories_file)
    if not isinstance(spec, dict) or not isinstance(spec.get("categories"), dict):
        raise DatasetError(categories_file,
                           "expected a mapping with 'categories: {category: [objects]}'")
    keypoints = spec.get("keypoints") or {}
    if not isinstance(keypoints, dict):
        raise DatasetError(categories_file, "'keypoints' must map categories to keypoints")
    cats, objects = {}, []
    for cat, names in spec["categories"].items():
        kps = keypoints.get(cat, DEFAULT_KEYPOINTS)
        try:
            kps = {str(k): tuple(float(x) for x in v) for k, v in kps.items()}
        except (AttributeError, TypeError, ValueError):
            raise DatasetError(categories_file,
                               f"keypoints of {cat!r} must map names to [x, y, z]") from None
        if any(len(v) != 3 for v in kps.values()):
            raise DatasetError(categories_file, f"keypoints of {cat!r} need 3 coordinates")
        cats[str(cat)] = Category(str(cat), kps)
        for name in _name_list(names, categories_file, f"categories.{cat}"):
            if not (meshes / name).is_dir():
                raise DatasetError(categories_file,
                                   f"object {name!r} has no folder in {meshes}")
            objects.append(_mesh_asset(meshes / name, str(cat)))
    if not objects:
        raise DatasetError(categories_file, "no objects listed under 'categories'")
    distractors = []
    for name in _name_list(spec.get("distractors") or [], categories_file, "distractors"):
        if not (meshes / name).is_dir():
            raise DatasetError(categories_file, f"distractor {name!r} has no folder in {meshes}")
        distractors.append(_mesh_asset(meshes / name, None))
    return ObjectSet(cats, tuple(objects), tuple(distractors))
