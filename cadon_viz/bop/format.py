"""BOP files: paths, parsing and validation (thodan/bop_toolkit, docs/bop_datasets_format.md).

A BOP dataset root holds ``models/`` (``models_info.json``, ``obj_{id:06d}.ply`` in
millimetres) and one folder per split (``test``, ``train_pbr``, ...) of scene folders
``{scene_id:06d}/`` with::

    scene_camera.json   im_id -> cam_K (row-major 3x3), depth_scale, optional
                        cam_R_w2c (row-major 3x3) and cam_t_w2c (mm)
    scene_gt.json       im_id -> [{obj_id, cam_R_m2c (row-major 3x3), cam_t_m2c (mm)}, ...]
    scene_gt_info.json  im_id -> [{bbox_visib, px_count_visib, ...}, ...]
    rgb/{im_id:06d}.png (or .jpg)
    depth/{im_id:06d}.png   uint16; millimetres = value * depth_scale
    mask_visib/{im_id:06d}_{gt_idx:06d}.png

Every reader here raises :class:`cadon_viz.data.DatasetError` naming the file; the
parsers take already-loaded JSON so they can be tested without files. Poses are
returned in metres as 4x4 matrices.
"""

from __future__ import annotations

import json
import re
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cadon_viz.data.errors import DatasetError
from cadon_viz.data.files import read_yaml

MM_PER_M = 1000.0
ROTATION_TOL = 1e-3  # largest |R R^T - I| entry accepted (BOP files round to ~1e-6)
_SCENE_NAME = re.compile(r"^\d{6}$")


@dataclass(frozen=True, eq=False)
class BopCamera:
    """One image's camera from ``scene_camera.json``.

    Attributes:
        K: 3x3 intrinsics.
        depth_scale: Millimetres per depth PNG unit.
        T_world_camera: 4x4 camera-to-world pose in metres, or None when the file has
            no ``cam_R_w2c`` / ``cam_t_w2c``.
    """

    K: np.ndarray
    depth_scale: float
    T_world_camera: np.ndarray | None


@dataclass(frozen=True, eq=False)
class BopGt:
    """One ground-truth object pose of ``scene_gt.json``.

    Attributes:
        obj_id: The object's id in ``models_info.json``.
        T_camera_object: 4x4 model-to-camera pose in metres.
    """

    obj_id: int
    T_camera_object: np.ndarray


@dataclass(frozen=True)
class ModelInfo:
    """One object model of ``models/models_info.json``.

    Attributes:
        obj_id: Integer object id.
        name: ``name`` of the entry if present, else ``obj_{id:06d}``.
        category: ``category`` of the entry if present (our extension), else None.
        diameter_mm: ``diameter`` (0 when absent).
    """

    obj_id: int
    name: str
    category: str | None = None
    diameter_mm: float = 0.0


# --------------------------------------------------------------------------- paths


def split_dir(root: Path, split: str) -> Path:
    return Path(root) / split


def scene_dir(root: Path, split: str, scene_id: int) -> Path:
    return split_dir(root, split) / f"{scene_id:06d}"


def models_dir(root: Path) -> Path:
    return Path(root) / "models"


def models_info_path(root: Path) -> Path:
    return models_dir(root) / "models_info.json"


def model_path(root: Path, obj_id: int) -> Path:
    return models_dir(root) / f"obj_{obj_id:06d}.ply"


def scene_camera_path(scene: Path) -> Path:
    return Path(scene) / "scene_camera.json"


def scene_gt_path(scene: Path) -> Path:
    return Path(scene) / "scene_gt.json"


def scene_gt_info_path(scene: Path) -> Path:
    return Path(scene) / "scene_gt_info.json"


def rgb_path(scene: Path, im_id: int) -> Path:
    """``rgb/{im_id:06d}.png``, or the ``.jpg`` when only that exists."""
    png = Path(scene) / "rgb" / f"{im_id:06d}.png"
    jpg = png.with_suffix(".jpg")
    return jpg if not png.is_file() and jpg.is_file() else png


def depth_path(scene: Path, im_id: int) -> Path:
    return Path(scene) / "depth" / f"{im_id:06d}.png"


def mask_visib_path(scene: Path, im_id: int, gt_idx: int) -> Path:
    return Path(scene) / "mask_visib" / f"{im_id:06d}_{gt_idx:06d}.png"


def scene_ids(root: Path, split: str) -> list[int]:
    """The scene ids of a split (its six-digit folder names), sorted.

    Raises:
        DatasetError: when the split folder is missing or holds no scene.
    """
    folder = split_dir(root, split)
    if not folder.is_dir():
        root = Path(root)
        have = sorted(p.name for p in root.iterdir() if p.is_dir()) if root.is_dir() else []
        raise DatasetError(folder, "split folder is missing (have: "
                                   f"{', '.join(have) or 'nothing'})")
    ids = sorted(int(p.name) for p in folder.iterdir()
                 if p.is_dir() and _SCENE_NAME.match(p.name))
    if not ids:
        raise DatasetError(folder, "holds no scene folder (expected six-digit names, e.g. 000001)")
    return ids


# --------------------------------------------------------------------------- JSON


def read_json(path: Path) -> Any:
    """Reads a JSON file.

    Raises:
        DatasetError: missing, not text or not valid JSON (with line and column).
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(path, "file is missing")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise DatasetError(path, f"not valid JSON (line {e.lineno}, column {e.colno}): "
                                 f"{e.msg}") from None
    except UnicodeDecodeError:
        raise DatasetError(path, "not a text file") from None


def _numbers(value: Any, count: int, field: str) -> np.ndarray:
    if not isinstance(value, list) or len(value) != count:
        raise ValueError(f"{field} must be a list of {count} numbers")
    try:
        out = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{field} holds a non-numeric value") from None
    if out.shape != (count,) or not np.all(np.isfinite(out)):
        raise ValueError(f"{field} must hold {count} finite numbers")
    return out


def rotation(value: Any, field: str) -> np.ndarray:
    """A row-major 3x3 rotation from a list of 9 numbers, re-orthonormalised.

    Raises:
        ValueError: when it is not 9 finite numbers or not a rotation (within
            :data:`ROTATION_TOL`, determinant +1).
    """
    R = _numbers(value, 9, field).reshape(3, 3)
    err = float(np.abs(R @ R.T - np.eye(3)).max())
    if err > ROTATION_TOL or np.linalg.det(R) <= 0:
        raise ValueError(f"{field} is not a rotation (|R R^T - I| up to {err:.3g}, "
                         f"det {np.linalg.det(R):.3g})")
    u, _, vt = np.linalg.svd(R)
    return u @ vt


def pose_matrix(R_value: Any, t_value: Any, r_field: str, t_field: str) -> np.ndarray:
    """4x4 pose in metres from BOP's row-major rotation and millimetre translation."""
    T = np.eye(4)
    T[:3, :3] = rotation(R_value, r_field)
    T[:3, 3] = _numbers(t_value, 3, t_field) / MM_PER_M
    return T


def _image_entries(data: Any, path: Path) -> dict[int, Any]:
    if not isinstance(data, dict) or not data:
        raise DatasetError(path, "expected a non-empty mapping from image id to entries")
    out: dict[int, Any] = {}
    for key, entry in data.items():
        try:
            out[int(key)] = entry
        except ValueError:
            raise DatasetError(path, f"key {key!r} is not an integer image id") from None
    return dict(sorted(out.items()))


def parse_scene_camera(data: Any, path: Path) -> dict[int, BopCamera]:
    """``scene_camera.json`` content as ``{im_id: BopCamera}``.

    Raises:
        DatasetError: naming the file and the image for a missing field, bad numbers,
            a non-rotation, non-positive focal lengths or depth scale, or images that
            mix entries with and without ``cam_R_w2c``.
    """
    out: dict[int, BopCamera] = {}
    for im_id, entry in _image_entries(data, path).items():
        try:
            if not isinstance(entry, dict):
                raise ValueError("entry must be a mapping")
            if "cam_K" not in entry:
                raise ValueError("missing cam_K")
            K = _numbers(entry["cam_K"], 9, "cam_K").reshape(3, 3)
            if K[0, 0] <= 0 or K[1, 1] <= 0:
                raise ValueError("cam_K focal lengths must be positive")
            if "depth_scale" not in entry:
                raise ValueError("missing depth_scale")
            scale = _numbers([entry["depth_scale"]], 1, "depth_scale")[0]
            if scale <= 0:
                raise ValueError(f"depth_scale must be positive, got {scale}")
            has_r, has_t = "cam_R_w2c" in entry, "cam_t_w2c" in entry
            if has_r != has_t:
                raise ValueError("cam_R_w2c and cam_t_w2c go together")
            T = None
            if has_r:
                w2c = pose_matrix(entry["cam_R_w2c"], entry["cam_t_w2c"], "cam_R_w2c",
                                  "cam_t_w2c")
                T = np.linalg.inv(w2c)
        except ValueError as e:
            raise DatasetError(path, f"image {im_id}: {e}") from None
        out[im_id] = BopCamera(K, float(scale), T)
    with_pose = {i for i, c in out.items() if c.T_world_camera is not None}
    if with_pose and len(with_pose) != len(out):
        missing = sorted(set(out) - with_pose)
        raise DatasetError(path, f"images {missing[:5]} have no cam_R_w2c/cam_t_w2c but others "
                                 f"do; give camera poses for all images or none")
    return out


def parse_scene_gt(data: Any, path: Path, known: set[int] | None = None
                   ) -> dict[int, tuple[BopGt, ...]]:
    """``scene_gt.json`` content as ``{im_id: (BopGt, ...)}`` in file order.

    Args:
        data: The loaded JSON.
        path: The file, for messages.
        known: Object ids of ``models_info.json``; an unknown id is an error.

    Raises:
        DatasetError: naming the file, the image and the entry.
    """
    out: dict[int, tuple[BopGt, ...]] = {}
    for im_id, entries in _image_entries(data, path).items():
        if not isinstance(entries, list):
            raise DatasetError(path, f"image {im_id}: expected a list of object poses")
        gts = []
        for gt_idx, entry in enumerate(entries):
            where = f"image {im_id}, entry {gt_idx}"
            try:
                if not isinstance(entry, dict):
                    raise ValueError("must be a mapping")
                for key in ("obj_id", "cam_R_m2c", "cam_t_m2c"):
                    if key not in entry:
                        raise ValueError(f"missing {key}")
                obj_id = entry["obj_id"]
                if isinstance(obj_id, bool) or not isinstance(obj_id, int):
                    raise ValueError(f"obj_id must be an integer, got {obj_id!r}")
                T = pose_matrix(entry["cam_R_m2c"], entry["cam_t_m2c"], "cam_R_m2c", "cam_t_m2c")
            except ValueError as e:
                raise DatasetError(path, f"{where}: {e}") from None
            if known is not None and obj_id not in known:
                raise DatasetError(path, f"{where}: obj_id {obj_id} is not in models_info.json")
            gts.append(BopGt(int(obj_id), T))
        out[im_id] = tuple(gts)
    return out


def parse_models_info(data: Any, path: Path) -> dict[int, ModelInfo]:
    """``models_info.json`` content as ``{obj_id: ModelInfo}``.

    Raises:
        DatasetError: when it is not a mapping of integer ids to mappings.
    """
    out: dict[int, ModelInfo] = {}
    for obj_id, entry in _image_entries(data, path).items():
        if not isinstance(entry, dict):
            raise DatasetError(path, f"object {obj_id}: expected a mapping")
        name = entry.get("name")
        category = entry.get("category")
        try:
            diameter = float(entry.get("diameter", 0.0))
        except (TypeError, ValueError):
            raise DatasetError(path, f"object {obj_id}: diameter is not a number") from None
        out[obj_id] = ModelInfo(obj_id, str(name) if name else f"obj_{obj_id:06d}",
                                str(category) if category else None, diameter)
    return out


def read_categories(path: Path, known: set[int]) -> dict[int, str]:
    """A user's category file, ``categories: {name: [obj ids]}``, as ``{obj_id: name}``.

    Raises:
        DatasetError: naming the file for bad YAML, a non-integer or unknown id, or an
            id listed under two categories.
    """
    data = read_yaml(path)
    cats = data.get("categories") if isinstance(data, dict) else None
    if not isinstance(cats, dict) or not cats:
        raise DatasetError(path, "expected 'categories: {name: [obj ids]}'")
    out: dict[int, str] = {}
    for name, ids in cats.items():
        if not isinstance(ids, list) or not all(isinstance(i, int) and not isinstance(i, bool)
                                                for i in ids):
            raise DatasetError(path, f"category {name!r}: expected a list of integer obj ids")
        for i in ids:
            if i not in known:
                raise DatasetError(path, f"category {name!r}: obj_id {i} is not in "
                                         f"models_info.json")
            if i in out:
                raise DatasetError(path, f"obj_id {i} is listed under {out[i]!r} and {name!r}")
            out[i] = str(name)
    return out


# --------------------------------------------------------------------------- PNG


def png_size(path: Path) -> tuple[int, int, int, int]:
    """``(width, height, bit_depth, colour_type)`` from a PNG's header, without decoding.

    Raises:
        DatasetError: missing file or not a PNG.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(path, "file is missing")
    with open(path, "rb") as f:
        head = f.read(29)
    if len(head) < 29 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise DatasetError(path, "not a PNG image")
    width, height, bit_depth, colour = struct.unpack(">IIBB", head[16:26])
    return width, height, bit_depth, colour
