"""Analytic RGB-D scenes for the tests: a shaded sphere (and optionally a floor) seen by
cameras on a ring, rendered exactly by ray casting."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cadon_viz.data import ObjectInfo, SceneMeta, SceneWriter
from cadon_viz.geometry import backproject, intrinsics_from_fov, look_at, pixel_grid


def ring_poses(n: int, radius: float = 0.6, height: float = 0.4, target=(0, 0, 0)) -> list:
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return [
        look_at(np.array([radius * np.cos(a), radius * np.sin(a), height]), np.asarray(target))
        for a in angles
    ]


def render_sphere(
    K: np.ndarray, T_world_camera: np.ndarray, width: int, height: int,
    center=(0.0, 0.0, 0.0), radius: float = 0.1, floor_z: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact depth (metres), colour and mask of a sphere (plus optional floor plane)."""
    uv = pixel_grid(height, width)
    rays_cam = backproject(uv, np.ones(len(uv)), K)  # z = 1 rays
    R, t = T_world_camera[:3, :3], T_world_camera[:3, 3]
    dirs = rays_cam @ R.T  # world directions with camera-z component 1
    c = np.asarray(center, dtype=np.float64)
    oc = t - c
    a = np.einsum("ij,ij->i", dirs, dirs)
    b = 2 * dirs @ oc
    disc = b * b - 4 * a * (oc @ oc - radius**2)
    s_sphere = np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), np.inf)
    s_sphere = np.where(s_sphere > 0, s_sphere, np.inf)
    s_floor = np.full_like(s_sphere, np.inf)
    if floor_z is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            s_floor = (floor_z - t[2]) / dirs[:, 2]
        s_floor = np.where(s_floor > 0, s_floor, np.inf)
    s = np.minimum(s_sphere, s_floor)
    hit_sphere = np.isfinite(s_sphere) & (s_sphere <= s_floor)
    depth = np.where(np.isfinite(s), s, 0.0)  # z-depth equals ray scale since ray z = 1
    points = t + dirs * np.where(np.isfinite(s), s, 0)[:, None]
    normal = (points - c) / radius
    colour = np.where(
        hit_sphere[:, None], (normal * 0.5 + 0.5) * 255, np.array([90.0, 90.0, 90.0])
    )
    colour = np.where(np.isfinite(s)[:, None], colour, 0)
    return (
        depth.reshape(height, width).astype(np.float32),
        colour.reshape(height, width, 3).astype(np.uint8),
        hit_sphere.reshape(height, width),
    )


def write_sphere_scene(
    scene_dir: Path, n_frames: int = 8, width: int = 80, height: int = 60,
    radius: float = 0.1, floor_z: float | None = None, indices: list[int] | None = None,
    tint: tuple[float, float, float] = (1.0, 1.0, 1.0), object_name: str = "sphere_0",
    category: str = "sphere",
) -> Path:
    """Writes a sphere scene; ``tint`` scales the sphere's colours (to make classes differ)."""
    K = intrinsics_from_fov(width, height, 60.0)
    meta = SceneMeta(objects=(ObjectInfo(1, object_name, category),))
    writer = SceneWriter(scene_dir, K, width, height, meta)
    indices = indices if indices is not None else list(range(n_frames))
    for index, T in zip(indices, ring_poses(len(indices)), strict=True):
        depth, rgb, mask = render_sphere(K, T, width, height, radius=radius, floor_z=floor_z)
        tinted = np.clip(rgb * np.asarray(tint, dtype=np.float64), 0, 255).astype(np.uint8)
        rgb = np.where(mask[..., None], tinted, rgb)
        writer.write_frame(index, rgb, depth, mask, T)
    return Path(scene_dir)


def write_two_category_spheres(root: Path) -> Path:
    """Four 48x36 sphere sequences of 4 frames: two red and two blue, categories red and blue."""
    for name, tint, cat in [("red_0", (1, 0.2, 0.2), "red"), ("red_1", (0.9, 0.3, 0.1), "red"),
                            ("blue_0", (0.2, 0.2, 1), "blue"), ("blue_1", (0.1, 0.5, 1), "blue")]:
        write_sphere_scene(root / name, n_frames=4, width=48, height=36, tint=tint,
                           object_name=name, category=cat, floor_z=-0.1)
    return root


def write_tinted_instances(root: Path, sequences: int = 2) -> Path:
    """Four instances (two red, two blue: categories red and blue), ``sequences`` 48x36
    sequences of 4 frames each, named ``INSTANCE_seqN`` (classification holds the last out)."""
    tints = {"red_0": ((1.0, 0.2, 0.2), "red"), "red_1": ((0.8, 0.3, 0.1), "red"),
             "blue_0": ((0.2, 0.2, 1.0), "blue"), "blue_1": ((0.1, 0.5, 0.9), "blue")}
    for name, (tint, category) in tints.items():
        for seq in range(sequences):
            write_sphere_scene(root / f"{name}_seq{seq}", n_frames=4, width=48, height=36,
                               tint=tint, object_name=name, category=category)
    return root
