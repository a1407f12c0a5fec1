"""Pure conversions between BOP annotations and the Dense Object Nets layout.

No file is read or written here: camera poses from the object poses of a static
scene, instance identities, instance masks from visible masks, depth units,
farthest-point keypoints on a model and their projection with a depth test.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from cadon_viz.bop.format import BopGt
from cadon_viz.geometry import invert_transform, project, sample_image, visible_in

InstanceKey = tuple[int, int]  # (obj_id, occurrence of that obj_id within an image's list)
POSE_TOL_M = 0.010  # objects of a static scene agree within 10 mm ...
POSE_TOL_DEG = 2.0  # ... and 2 degrees
VISIBILITY_TOL_M = 0.015  # |depth image - keypoint depth| for a visible keypoint (BOP's delta)


def instance_keys(gts: Sequence[BopGt]) -> list[InstanceKey]:
    """``(obj_id, k)`` per entry: the k-th entry of that object in the image's list.

    In a static scene BOP lists the objects in the same order in every image, so the
    key names the same physical instance across images (two cans stay apart).
    """
    seen: dict[int, int] = {}
    keys = []
    for gt in gts:
        k = seen.get(gt.obj_id, 0)
        seen[gt.obj_id] = k + 1
        keys.append((gt.obj_id, k))
    return keys


def assign_instances(gts: Mapping[int, Sequence[BopGt]]) -> dict[InstanceKey, int]:
    """Instance ids ``1..n`` in order of first appearance over the images (sorted ids)."""
    ids: dict[InstanceKey, int] = {}
    for im_id in sorted(gts):
        for key in instance_keys(gts[im_id]):
            ids.setdefault(key, len(ids) + 1)
    return ids


def pose_difference(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """``(translation in metres, rotation angle in degrees)`` between two poses."""
    dt = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    cos = (np.trace(T_a[:3, :3].T @ T_b[:3, :3]) - 1.0) / 2.0
    return dt, float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def derive_camera_poses(
    gts: Mapping[int, Sequence[BopGt]], tol_m: float = POSE_TOL_M, tol_deg: float = POSE_TOL_DEG
) -> tuple[dict[int, np.ndarray], dict[InstanceKey, np.ndarray]]:
    """Camera poses of a static scene from its object poses.

    The first image's camera is the world frame. Each later image is placed by the
    first of its objects already placed (``T_world_camera = T_world_object
    T_camera_object^-1``); every other object it shows must then land where earlier
    images put it, within ``tol_m`` and ``tol_deg``.

    Returns:
        ``({im_id: T_world_camera}, {instance: T_world_object})``.

    Raises:
        ValueError: naming the image and object when an image shares no object with
            the earlier ones or two objects disagree about where the camera is.
    """
    world: dict[InstanceKey, np.ndarray] = {}
    placed_by: dict[InstanceKey, int] = {}
    cameras: dict[int, np.ndarray] = {}
    for im_id in sorted(gts):
        keys = instance_keys(gts[im_id])
        if not cameras:
            T_wc = np.eye(4)
        else:
            anchor = next((i for i, k in enumerate(keys) if k in world), None)
            if anchor is None:
                raise ValueError(f"image {im_id} shares no object with the earlier images, so "
                                 f"its camera cannot be placed from the object poses")
            T_wc = world[keys[anchor]] @ invert_transform(gts[im_id][anchor].T_camera_object)
        for key, gt in zip(keys, gts[im_id], strict=True):
            T_wo = T_wc @ gt.T_camera_object
            if key not in world:
                world[key], placed_by[key] = T_wo, im_id
                continue
            dt, dr = pose_difference(world[key], T_wo)
            if dt > tol_m or dr > tol_deg:
                raise ValueError(
                    f"image {im_id}: object {key[0]} (entry {keys.index(key)}) lies "
                    f"{dt * 1000:.1f} mm / {dr:.2f} deg from where image {placed_by[key]} puts "
                    f"it (tolerance "
                    f"{tol_m * 1000:g} mm / {tol_deg:g} deg): the objects move relative to each "
                    f"other, so camera poses cannot come from the object poses (give "
                    f"cam_R_w2c/cam_t_w2c in scene_camera.json)")
        cameras[im_id] = T_wc
    return cameras, world


def world_object_poses(
    cameras: Mapping[int, np.ndarray], gts: Mapping[int, Sequence[BopGt]]
) -> dict[InstanceKey, np.ndarray]:
    """Each instance's world pose, from the first image that shows it."""
    out: dict[InstanceKey, np.ndarray] = {}
    for im_id in sorted(gts):
        for key, gt in zip(instance_keys(gts[im_id]), gts[im_id], strict=True):
            out.setdefault(key, cameras[im_id] @ gt.T_camera_object)
    return out


def instance_mask(masks: Sequence[np.ndarray], ids: Sequence[int]) -> np.ndarray:
    """uint16 instance ids from per-object visible masks; the earlier entry keeps a pixel
    two masks claim."""
    out = np.zeros(masks[0].shape[:2] if masks else (0, 0), dtype=np.uint16)
    for mask, iid in zip(reversed(masks), reversed(ids), strict=True):
        out[mask > 0] = iid
    return out


def depth_to_mm(raw: np.ndarray, depth_scale: float) -> np.ndarray:
    """BOP depth PNG values (``mm = value * depth_scale``) as uint16 millimetres."""
    if depth_scale == 1.0:
        return raw.astype(np.uint16, copy=False)
    mm = raw.astype(np.float32) * np.float32(depth_scale)
    return np.rint(np.minimum(mm, 65535.0)).astype(np.uint16)


def farthest_points(vertices: np.ndarray, k: int) -> np.ndarray:
    """``k`` farthest-point samples of a vertex set, deterministic.

    The first is the vertex farthest from the centroid; each next one the vertex
    farthest from those chosen. Fewer than ``k`` distinct vertices give them all.
    """
    v = np.unique(np.asarray(vertices, dtype=np.float64), axis=0)
    if len(v) == 0:
        return v.reshape(0, 3)
    chosen = [int(np.argmax(np.linalg.norm(v - v.mean(axis=0), axis=1)))]
    dist = np.linalg.norm(v - v[chosen[0]], axis=1)
    while len(chosen) < min(k, len(v)):
        nxt = int(np.argmax(dist))
        chosen.append(nxt)
        dist = np.minimum(dist, np.linalg.norm(v - v[nxt], axis=1))
    return v[chosen]


def keypoint_names(count: int, object_name: str, shared: bool) -> list[str]:
    """``kp00``, ``kp01``, ...; prefixed ``<object>.`` when the category holds several
    objects (farthest points of different models do not correspond)."""
    return [f"{object_name}.kp{i:02d}" if shared else f"kp{i:02d}" for i in range(count)]


def project_keypoints(
    points: np.ndarray,
    T_camera_object: np.ndarray,
    K: np.ndarray,
    depth_m: np.ndarray,
    ids: np.ndarray,
    instance_id: int,
    tol_m: float = VISIBILITY_TOL_M,
) -> list[list]:
    """``[u, v, z, visible]`` per model point (metres, object frame) in one image.

    Visible: the depth image at the rounded pixel is within ``tol_m`` of the point's
    depth and the pixel belongs to the instance's visible mask.
    """
    pts = np.asarray(points, dtype=np.float64)
    cam = pts @ T_camera_object[:3, :3].T + T_camera_object[:3, 3]
    uv, z = project(cam, K)
    vis = visible_in(uv, z, depth_m, abs_tol=tol_m, rel_tol=0.0)
    vis &= sample_image(ids, np.nan_to_num(uv)) == instance_id
    return [[round(float(a), 4), round(float(b), 4), round(float(c), 5), bool(d)]
            for (a, b), c, d in zip(uv, z, vis, strict=True)]
