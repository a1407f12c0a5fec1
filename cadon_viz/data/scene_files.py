"""The formats of a scene's files: colour and depth PNGs, masks, canonical coordinates,
ROS CameraInfo and ``pose_data.yaml`` (where each lives: :mod:`cadon_viz.data.layout`).

Every reader raises :class:`DatasetError` naming the file; every writer is atomic
(:mod:`cadon_viz.data.files`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from cadon_viz.data.errors import DatasetError
from cadon_viz.data.files import atomic_write_bytes, atomic_write_yaml, dump_yaml, read_yaml

DEPTH_SCALE = 1000.0  # depth PNG units per metre
# the simulator's keypoints projected into every frame (layout.projected_keypoints_path)
PROJECTED_KEYPOINTS_FORMAT = "cadon_viz.sim.keypoints/1"
CANONICAL_RANGE = 1.0  # canonical coordinates live in [-1, 1]


def write_png(path: Path, image: np.ndarray) -> None:
    """Writes an array as PNG (RGB order for 3-channel images) atomically."""
    if image.ndim == 3 and image.shape[2] == 3:
        image = cv2.cvtColor(image, cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(image))
    if not ok:
        raise DatasetError(path, "could not encode the image as PNG")
    atomic_write_bytes(path, buf.tobytes())


def _read_png(path: Path, flags: int) -> np.ndarray:
    path = Path(path)
    if not path.is_file():
        raise DatasetError(path, "file is missing")
    data = np.fromfile(path, dtype=np.uint8)
    if data.size == 0:
        raise DatasetError(path, "file is empty")
    image = cv2.imdecode(data, flags)
    if image is None:
        raise DatasetError(path, "not a readable PNG image (corrupt or truncated)")
    return image


def read_rgb(path: Path) -> np.ndarray:
    """Reads a colour image as ``uint8 (H, W, 3)`` RGB."""
    image = _read_png(path, cv2.IMREAD_UNCHANGED)
    if image.dtype != np.uint8:
        raise DatasetError(path, f"colour image must be 8-bit, found {image.dtype}")
    if image.ndim == 2:
        raise DatasetError(path, "colour image has one channel, expected 3 (RGB)")
    if image.shape[2] == 4:
        image = image[:, :, :3]
    elif image.shape[2] != 3:
        raise DatasetError(path, f"colour image has {image.shape[2]} channels, expected 3")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def read_depth(path: Path) -> np.ndarray:
    """Reads a uint16 millimetre depth PNG as ``float32 (H, W)`` metres (0 = no return)."""
    image = _read_png(path, cv2.IMREAD_UNCHANGED)
    if image.ndim != 2:
        raise DatasetError(path, f"depth image must have one channel, found shape {image.shape}")
    if image.dtype != np.uint16:
        raise DatasetError(path, f"depth image must be uint16 millimetres, found {image.dtype}")
    return image.astype(np.float32) / DEPTH_SCALE


def depth_to_mm(depth_m: np.ndarray) -> np.ndarray:
    """Metres as the uint16 millimetres a depth PNG holds; non-finite, negative or too
    far becomes 0."""
    mm = np.asarray(depth_m, dtype=np.float32) * np.float32(DEPTH_SCALE)  # a new array
    mm[~(mm < 65535.5)] = 0  # NaN, +inf and beyond the uint16 range
    np.maximum(mm, 0, out=mm)  # negative and -inf
    return np.rint(mm, out=mm).astype(np.uint16)


def write_depth(path: Path, depth: np.ndarray) -> None:
    """Writes depth in metres (float), or already in uint16 millimetres, as a depth PNG."""
    depth = np.asarray(depth)
    write_png(path, depth if depth.dtype == np.uint16 else depth_to_mm(depth))


def read_mask(path: Path) -> np.ndarray:
    """Reads a 0/1 (or 0/255) object mask as ``bool (H, W)``."""
    image = _read_png(path, cv2.IMREAD_UNCHANGED)
    if image.ndim == 3:
        raise DatasetError(path, f"mask must have one channel, found shape {image.shape}")
    values = np.unique(image)
    if not (set(values.tolist()) <= {0, 1} or set(values.tolist()) <= {0, 255}):
        raise DatasetError(path, f"mask values must be 0/1, found {values[:8].tolist()}")
    return image > 0


def write_mask(path: Path, mask: np.ndarray) -> None:
    write_png(path, (np.asarray(mask) > 0).astype(np.uint8))


def read_instance_mask(path: Path) -> np.ndarray:
    """Reads per-pixel instance ids as ``int32 (H, W)``; 0 is background."""
    image = _read_png(path, cv2.IMREAD_UNCHANGED)
    if image.ndim != 2 or image.dtype not in (np.uint8, np.uint16):
        raise DatasetError(path, "instance mask must be one 8- or 16-bit channel of ids")
    return image.astype(np.int32)


def write_instance_mask(path: Path, ids: np.ndarray) -> None:
    ids = np.asarray(ids)
    if ids.dtype != np.uint16:
        if ids.min(initial=0) < 0 or ids.max(initial=0) > 65535:
            raise ValueError("instance ids must lie in 0..65535")
        ids = ids.astype(np.uint16)
    write_png(path, ids)


def encode_canonical(values: np.ndarray) -> np.ndarray:
    """Canonical coordinates in [-1, 1] as the uint16 values :func:`write_canonical`
    stores (1..65535; 0 is kept for pixels off every object)."""
    v = np.clip(np.asarray(values, dtype=np.float64), -1.0, 1.0)
    return np.round((v + 1.0) / 2.0 * 65534.0 + 1.0).astype(np.uint16)


def write_canonical(path: Path, coords: np.ndarray) -> None:
    """Writes ``(H, W, 3)`` canonical coordinates in [-1, 1] (NaN = no object) losslessly
    enough (about 3e-5) as a 16-bit PNG; value 0 marks pixels off every object.
    A uint16 array is taken as already encoded (:func:`encode_canonical`)."""
    c = np.asarray(coords)
    if c.ndim != 3 or c.shape[2] != 3:
        raise ValueError(f"canonical coordinates must be (H, W, 3), got {c.shape}")
    if c.dtype == np.uint16:
        encoded = np.ascontiguousarray(c)
    else:
        finite = np.isfinite(c[..., 0]) & np.isfinite(c[..., 1]) & np.isfinite(c[..., 2])
        encoded = np.zeros(c.shape, dtype=np.uint16)
        encoded[finite] = encode_canonical(c[finite])  # objects cover a fraction of it
    ok, buf = cv2.imencode(".png", encoded)  # channel order kept as x, y, z on purpose
    if not ok:
        raise DatasetError(path, "could not encode canonical coordinates")
    atomic_write_bytes(path, buf.tobytes())


def read_canonical(path: Path) -> np.ndarray:
    """Reads canonical coordinates written by :func:`write_canonical` as float32, NaN off-object."""
    image = _read_png(path, cv2.IMREAD_UNCHANGED)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint16:
        raise DatasetError(path, "canonical coordinates must be a 3-channel 16-bit PNG")
    coords = (image.astype(np.float32) - 1.0) / 65534.0 * 2.0 - 1.0
    coords[image[..., 0] == 0] = np.nan
    return coords


def read_camera_info(path: Path) -> tuple[np.ndarray, int, int]:
    """Reads ROS CameraInfo yaml.

    Returns:
        ``(K, width, height)`` with ``K`` a float64 3x3 matrix.
    """
    info = read_yaml(path)
    if not isinstance(info, dict):
        raise DatasetError(path, "expected a mapping with image_width, image_height, camera_matrix")
    try:
        width = int(info["image_width"])
        height = int(info["image_height"])
        cm = info["camera_matrix"]
        data = np.asarray(cm["data"], dtype=np.float64)
        rows, cols = int(cm.get("rows", 3)), int(cm.get("cols", 3))
    except KeyError as e:
        raise DatasetError(path, f"missing field {e.args[0]!r}") from None
    except (TypeError, ValueError) as e:
        raise DatasetError(path, f"malformed field: {e}") from None
    if (rows, cols) != (3, 3) or data.size != 9:
        raise DatasetError(path, f"camera_matrix must be 3x3 (9 numbers), found {data.size}")
    K = data.reshape(3, 3)
    if not np.all(np.isfinite(K)):
        raise DatasetError(path, "camera_matrix contains NaN or inf")
    if K[0, 0] <= 0 or K[1, 1] <= 0:
        raise DatasetError(path, "camera_matrix focal lengths must be positive")
    if width <= 0 or height <= 0:
        raise DatasetError(path, f"image size must be positive, found {width}x{height}")
    return K, width, height


def write_camera_info(path: Path, K: np.ndarray, width: int, height: int) -> None:
    K = np.asarray(K, dtype=np.float64)
    P = np.hstack([K, np.zeros((3, 1))])
    atomic_write_yaml(
        path,
        {
            "image_width": int(width),
            "image_height": int(height),
            "camera_name": "rgb",
            "distortion_model": "plumb_bob",
            "camera_matrix": {"rows": 3, "cols": 3, "data": [float(x) for x in K.ravel()]},
            "distortion_coefficients": {"rows": 1, "cols": 5, "data": [0.0] * 5},
            "rectification_matrix": {
                "rows": 3,
                "cols": 3,
                "data": [float(x) for x in np.eye(3).ravel()],
            },
            "projection_matrix": {"rows": 3, "cols": 4, "data": [float(x) for x in P.ravel()]},
        },
    )


def read_projected_keypoints(path: Path) -> dict:
    """Reads a scene's projected keypoint file (written by the simulator or the BOP import).

    Raises:
        DatasetError: if the file is missing, malformed or of another format.
    """
    data = read_yaml(path)
    if not isinstance(data, dict) or data.get("format") != PROJECTED_KEYPOINTS_FORMAT:
        raise DatasetError(
            path, f"not a simulation keypoint file (format {PROJECTED_KEYPOINTS_FORMAT})")
    return data


def pose_entry_to_matrix(entry: Any) -> np.ndarray:
    """``camera_to_world`` entry (quaternion w,x,y,z + translation) to a 4x4 matrix.

    Raises:
        ValueError: with a readable reason when the entry is malformed.
    """
    if not isinstance(entry, dict) or "camera_to_world" not in entry:
        raise ValueError("entry has no camera_to_world")
    c2w = entry["camera_to_world"]
    try:
        q = c2w["quaternion"]
        t = c2w["translation"]
        quat = np.array([q["x"], q["y"], q["z"], q["w"]], dtype=np.float64)
        trans = np.array([t["x"], t["y"], t["z"]], dtype=np.float64)
    except (KeyError, TypeError) as e:
        raise ValueError(f"camera_to_world is missing {e}") from None
    except ValueError:
        raise ValueError("camera_to_world has a non-numeric value") from None
    if not (np.all(np.isfinite(quat)) and np.all(np.isfinite(trans))):
        raise ValueError("pose contains NaN or inf")
    norm = np.linalg.norm(quat)
    if abs(norm - 1.0) > 1e-3:
        raise ValueError(f"quaternion is not a rotation (norm {norm:.4f}, expected 1)")
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(quat / norm).as_matrix()
    T[:3, 3] = trans
    return T


def matrix_to_pose_entry(T: np.ndarray) -> dict:
    T = np.asarray(T, dtype=np.float64)
    x, y, z, w = Rotation.from_matrix(T[:3, :3]).as_quat()
    tx, ty, tz = T[:3, 3]
    return {
        "camera_to_world": {
            "quaternion": {"w": float(w), "x": float(x), "y": float(y), "z": float(z)},
            "translation": {"x": float(tx), "y": float(ty), "z": float(tz)},
        }
    }


def read_pose_data(path: Path) -> dict[int, np.ndarray]:
    """Reads ``pose_data.yaml`` into ``{frame index: T_world_camera}``.

    Raises:
        DatasetError: naming the file and every bad entry.
    """
    raw = read_yaml(path)
    if raw is None:
        raise DatasetError(path, "pose file is empty")
    if not isinstance(raw, dict):
        raise DatasetError(path, "expected a mapping from frame index to camera_to_world")
    poses: dict[int, np.ndarray] = {}
    bad: list[str] = []
    for key, entry in raw.items():
        try:
            index = int(key)
        except (TypeError, ValueError):
            bad.append(f"key {key!r} is not an integer frame index")
            continue
        try:
            poses[index] = pose_entry_to_matrix(entry)
        except ValueError as e:
            bad.append(f"frame {index}: {e}")
    if bad:
        raise DatasetError(path, "; ".join(bad))
    return dict(sorted(poses.items()))


def pose_entry_text(index: int, T: np.ndarray) -> str:
    """One frame's ``pose_data.yaml`` entry as yaml text (entries concatenate into the file)."""
    entry = matrix_to_pose_entry(T)
    entry["rgb_image_filename"] = f"{index:06d}_rgb.png"
    entry["depth_image_filename"] = f"{index:06d}_depth.png"
    return dump_yaml({int(index): entry})
