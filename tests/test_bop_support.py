"""A tiny BOP dataset written by hand from the format's specification (this module holds
no tests): box models as PLY, images rendered by casting one ray per pixel.

Scene 1 shows object 1 alone (single-object, no camera poses in scene_camera.json,
depth_scale 0.1); scene 2 shows objects 1 and 2 (multi-object, cam_R_w2c/cam_t_w2c
given, depth_scale 1); scene 3 object 1 alone again from mirrored viewpoints (so
single-object pairs exist). Three images of 64x48 each, image ids 0, 5, 10.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from cadon_viz.geometry import invert_transform, look_at

WIDTH, HEIGHT = 64, 48
K = np.array([[80.0, 0.0, 31.5], [0.0, 80.0, 23.5], [0.0, 0.0, 1.0]])
IMAGE_IDS = (0, 5, 10)
HALF_MM = {1: np.array([50.0, 50.0, 50.0]), 2: np.array([40.0, 30.0, 60.0])}
COLOURS = {1: np.array([200, 60, 40]), 2: np.array([40, 90, 210])}
EYES = (np.array([0.05, -0.45, 0.45]), np.array([0.35, -0.3, 0.4]),
        np.array([-0.3, -0.35, 0.42]))


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _pose(R: np.ndarray, t: tuple[float, float, float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


# world poses (metres) of the two objects; a static scene
T_WORLD_OBJECT = {1: _pose(_rot_z(0.4), (-0.07, 0.0, 0.05)),
                  2: _pose(_rot_z(-0.3), (0.08, 0.03, 0.06))}


def model_vertices_mm(obj_id: int) -> np.ndarray:
    """8 corners and 6 face centres of a box model, millimetres."""
    h = HALF_MM[obj_id]
    corners = [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    centres = [[s if a == i else 0 for a in range(3)] for i in range(3) for s in (-1, 1)]
    return np.array(corners + centres, dtype=np.float64) * h


def model_ply(obj_id: int) -> str:
    """An ascii PLY of the box: each face a fan of 4 triangles around its centre."""
    v = model_vertices_mm(obj_id)
    corner = {tuple(np.sign(p).astype(int)): i for i, p in enumerate(v[:8])}
    faces = []
    for axis in range(3):
        for s in (-1, 1):
            centre = 8 + 2 * axis + (s > 0)
            others = [a for a in range(3) if a != axis]
            ring = []
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                key = [0, 0, 0]
                key[axis], key[others[0]], key[others[1]] = s, a, b
                ring.append(corner[tuple(key)])
            faces += [(centre, ring[i], ring[(i + 1) % 4]) for i in range(4)]
    lines = ["ply", "format ascii 1.0", "comment bop fixture", f"element vertex {len(v)}",
             "property float x", "property float y", "property float z",
             f"element face {len(faces)}", "property list uchar int vertex_indices",
             "end_header"]
    lines += [f"{a} {b} {c}" for a, b, c in v]
    lines += [f"3 {a} {b} {c}" for a, b, c in faces]
    return "\n".join(lines) + "\n"


def render(T_world_camera: np.ndarray, objects: tuple[int, ...]
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(rgb uint8, depth metres (0 = nothing), instance index into objects + 1)``."""
    u, v = np.meshgrid(np.arange(WIDTH, dtype=np.float64), np.arange(HEIGHT, dtype=np.float64))
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    depth = np.full((HEIGHT, WIDTH), np.inf)
    owner = np.zeros((HEIGHT, WIDTH), dtype=np.int32)
    shade = np.zeros((HEIGHT, WIDTH))
    for n, obj_id in enumerate(objects, start=1):
        T_oc = invert_transform(T_world_object_of(obj_id)) @ T_world_camera
        origin = T_oc[:3, 3]
        d = rays @ T_oc[:3, :3].T  # ray directions in the object frame, camera z = 1
        h = HALF_MM[obj_id] / 1000.0
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (-h - origin) / d, (h - origin) / d
        near = np.nanmax(np.minimum(t1, t2), axis=-1)
        far = np.nanmin(np.maximum(t1, t2), axis=-1)
        hit = (near <= far) & (near > 0) & (near < depth)
        depth[hit], owner[hit] = near[hit], n
        axis = np.nanargmax(np.minimum(t1, t2), axis=-1)
        shade[hit] = (0.6 + 0.2 * axis)[hit]
    rgb = np.full((HEIGHT, WIDTH, 3), 90, dtype=np.uint8)
    for n, obj_id in enumerate(objects, start=1):
        rgb[owner == n] = (COLOURS[obj_id][None, :] * shade[owner == n][:, None]).astype(np.uint8)
    depth[~np.isfinite(depth)] = 0.0
    return rgb, depth, owner


def T_world_object_of(obj_id: int) -> np.ndarray:
    return T_WORLD_OBJECT[obj_id]


@dataclass(frozen=True)
class SceneTruth:
    """What the fixture put in one scene."""

    scene_id: int
    objects: tuple[int, ...]
    T_world_camera: dict[int, np.ndarray]
    depth_scale: float
    with_w2c: bool


def _row(R: np.ndarray) -> list[float]:
    return [float(x) for x in np.asarray(R).ravel()]


def write_scene(root: Path, split: str, scene_id: int, objects: tuple[int, ...],
                depth_scale: float, with_w2c: bool, mirror: bool = False) -> SceneTruth:
    folder = root / split / f"{scene_id:06d}"
    for sub in ("rgb", "depth", "mask_visib"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    cameras, gts, infos, poses = {}, {}, {}, {}
    for im_id, eye in zip(IMAGE_IDS, EYES, strict=True):
        if mirror:
            eye = eye * np.array([-1.0, 1.0, 1.0])
        T_wc = look_at(eye, np.array([0.0, 0.0, 0.05]))
        poses[im_id] = T_wc
        rgb, depth, owner = render(T_wc, objects)
        cv2.imwrite(str(folder / "rgb" / f"{im_id:06d}.png"), rgb[:, :, ::-1])
        raw = np.rint(depth * 1000.0 / depth_scale).astype(np.uint16)
        cv2.imwrite(str(folder / "depth" / f"{im_id:06d}.png"), raw)
        cam = {"cam_K": _row(K), "depth_scale": depth_scale}
        if with_w2c:
            T_cw = invert_transform(T_wc)
            cam |= {"cam_R_w2c": _row(T_cw[:3, :3]), "cam_t_w2c": _row(T_cw[:3, 3] * 1000)}
        cameras[str(im_id)] = cam
        gts[str(im_id)], infos[str(im_id)] = [], []
        for gt_idx, obj_id in enumerate(objects):
            T_co = invert_transform(T_wc) @ T_WORLD_OBJECT[obj_id]
            gts[str(im_id)].append({"cam_R_m2c": _row(T_co[:3, :3]),
                                    "cam_t_m2c": _row(T_co[:3, 3] * 1000), "obj_id": obj_id})
            mask = (owner == gt_idx + 1).astype(np.uint8) * 255
            cv2.imwrite(str(folder / "mask_visib" / f"{im_id:06d}_{gt_idx:06d}.png"), mask)
            rows, cols = np.nonzero(mask)
            bbox = ([int(cols.min()), int(rows.min()), int(np.ptp(cols)) + 1,
                     int(np.ptp(rows)) + 1] if rows.size else [-1, -1, -1, -1])
            infos[str(im_id)].append({"bbox_visib": bbox, "px_count_visib": int(rows.size)})
    for name, data in (("scene_camera", cameras), ("scene_gt", gts), ("scene_gt_info", infos)):
        (folder / f"{name}.json").write_text(json.dumps(data, indent=2))
    return SceneTruth(scene_id, objects, poses, depth_scale, with_w2c)


def write_bop_fixture(root: Path, split: str = "test", multi_w2c: bool = True
                      ) -> dict[int, SceneTruth]:
    """Writes the fixture BOP root; returns what each scene holds."""
    root = Path(root)
    models = root / "models"
    models.mkdir(parents=True, exist_ok=True)
    info = {}
    for obj_id in HALF_MM:
        (models / f"obj_{obj_id:06d}.ply").write_text(model_ply(obj_id))
        h = HALF_MM[obj_id]
        info[str(obj_id)] = {"diameter": float(2 * np.linalg.norm(h)),
                             "min_x": -h[0], "min_y": -h[1], "min_z": -h[2],
                             "size_x": 2 * h[0], "size_y": 2 * h[1], "size_z": 2 * h[2]}
    (models / "models_info.json").write_text(json.dumps(info))
    return {1: write_scene(root, split, 1, (1,), 0.1, False),
            2: write_scene(root, split, 2, (1, 2), 1.0, multi_w2c),
            3: write_scene(root, split, 3, (1,), 1.0, True, mirror=True)}


def project_mm(points_mm: np.ndarray, T_camera_object: np.ndarray) -> np.ndarray:
    """Pixel positions of model points (mm, object frame) in a camera."""
    p = points_mm / 1000.0 @ T_camera_object[:3, :3].T + T_camera_object[:3, 3]
    uvw = p @ K.T
    return uvw[:, :2] / uvw[:, 2:]
