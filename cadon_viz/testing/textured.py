"""Analytic textured RGB-D scenes for the Dense Object Nets tests and benches.

An object sphere with a colourful, non-repeating texture computed from the
surface point, an optional untextured-mask occluder sphere, and a textured
floor, rendered exactly by ray casting and written through ``SceneWriter``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cadon_viz.data import ObjectInfo, SceneMeta, SceneWriter
from cadon_viz.geometry import backproject, intrinsics_from_fov, look_at, pixel_grid

OBJECT_CENTER = np.array([0.0, 0.0, 0.0])
OBJECT_RADIUS = 0.1
OCCLUDER_CENTER = np.array([0.16, 0.1, 0.02])
OCCLUDER_RADIUS = 0.05
FLOOR_Z = -0.1


@dataclass(frozen=True)
class Render:
    """Exact render of one view: depth (m), colour, object mask, hit points, hit ids."""

    depth: np.ndarray
    rgb: np.ndarray
    mask: np.ndarray
    points: np.ndarray  # (H, W, 3) world points, NaN where nothing was hit
    hit: np.ndarray  # (H, W) 0 nothing, 1 object, 2 occluder, 3 floor


def texture(points: np.ndarray, seed: int) -> np.ndarray:
    """Smooth, non-repeating colours in [0, 1] from 3D points (two octaves of waves)."""
    rng = np.random.default_rng(seed)
    out = np.zeros(points.shape[:-1] + (3,))
    for freq, amp in ((25.0, 0.6), (60.0, 0.4)):
        directions = rng.normal(size=(3, 3))
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        phase = rng.uniform(0, 2 * np.pi, size=3)
        out += amp * (0.5 + 0.5 * np.sin(freq * points @ directions.T + phase))
    return np.clip(out, 0, 1)


def _sphere_hit(origin, dirs, center, radius):
    oc = origin - center
    a = np.einsum("ij,ij->i", dirs, dirs)
    b = 2 * dirs @ oc
    disc = b * b - 4 * a * (oc @ oc - radius**2)
    s = np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), np.inf)
    return np.where(s > 0, s, np.inf)


def render(
    K: np.ndarray, T_world_camera: np.ndarray, width: int, height: int,
    occluder: bool = True, floor: bool = True, seed: int = 0,
) -> Render:
    """Ray casts the scene from one camera (z-depth equals the ray scale: rays have z = 1)."""
    uv = pixel_grid(height, width)
    dirs = backproject(uv, np.ones(len(uv)), K) @ T_world_camera[:3, :3].T
    origin = T_world_camera[:3, 3]
    hits = [_sphere_hit(origin, dirs, OBJECT_CENTER, OBJECT_RADIUS)]
    hits.append(
        _sphere_hit(origin, dirs, OCCLUDER_CENTER, OCCLUDER_RADIUS)
        if occluder else np.full(len(uv), np.inf)
    )
    s_floor = np.full(len(uv), np.inf)
    if floor:
        with np.errstate(divide="ignore", invalid="ignore"):
            s_floor = (FLOOR_Z - origin[2]) / dirs[:, 2]
        s_floor = np.where(s_floor > 0, s_floor, np.inf)
    hits.append(s_floor)
    stacked = np.stack(hits)
    s = stacked.min(0)
    which = np.where(np.isfinite(s), stacked.argmin(0) + 1, 0)
    points = origin + dirs * np.where(np.isfinite(s), s, 0)[:, None]
    colour = np.zeros((len(uv), 3))
    colour[which == 1] = texture(points[which == 1] - OBJECT_CENTER, seed)
    colour[which == 2] = np.array([0.9, 0.2, 0.2])
    floor_px = which == 3
    checker = (np.floor(points[floor_px, 0] / 0.05) + np.floor(points[floor_px, 1] / 0.05)) % 2
    colour[floor_px] = (0.35 + 0.2 * checker)[:, None]
    points[which == 0] = np.nan
    return Render(
        depth=np.where(np.isfinite(s), s, 0.0).reshape(height, width).astype(np.float32),
        rgb=(colour * 255).round().astype(np.uint8).reshape(height, width, 3),
        mask=(which == 1).reshape(height, width),
        points=points.reshape(height, width, 3),
        hit=which.reshape(height, width),
    )


def camera_poses(n: int, seed: int = 0) -> list[np.ndarray]:
    """Cameras around the object at varied heights and distances, looking near its centre."""
    rng = np.random.default_rng(seed)
    poses = []
    for i in range(n):
        angle = 2 * np.pi * i / n + rng.uniform(-0.1, 0.1)
        radius = rng.uniform(0.42, 0.55)
        eye = np.array([radius * np.cos(angle), radius * np.sin(angle), rng.uniform(0.15, 0.4)])
        poses.append(look_at(eye, OBJECT_CENTER + rng.uniform(-0.02, 0.02, size=3)))
    return poses


def write_textured_scene(
    scene_dir: Path, n_frames: int = 12, width: int = 80, height: int = 64,
    occluder: bool = True, seed: int = 0, hfov_deg: float = 50.0,
) -> Path:
    """Writes a single-object sequence of the textured sphere; returns the folder."""
    K = intrinsics_from_fov(width, height, hfov_deg)
    meta = SceneMeta(objects=(ObjectInfo(1, "sphere_0", "sphere"),))
    writer = SceneWriter(scene_dir, K, width, height, meta)
    for index, T in enumerate(camera_poses(n_frames, seed)):
        r = render(K, T, width, height, occluder=occluder, seed=seed)
        writer.write_frame(index, r.rgb, r.depth, r.mask, T)
    return Path(scene_dir)


def write_textured_dataset(
    root: Path, n_scenes: int = 1, n_frames: int = 12, width: int = 80, height: int = 64,
    occluder: bool = True,
) -> Path:
    """A dataset folder of ``n_scenes`` textured sequences (one texture seed each)."""
    for i in range(n_scenes):
        write_textured_scene(
            Path(root) / f"sphere_{i:02d}", n_frames, width, height, occluder, seed=i
        )
    return Path(root)
