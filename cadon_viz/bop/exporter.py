"""``export-bop``: simulated scenes of the Dense Object Nets layout in BOP format.

Each scene becomes ``<out>/<split>/{scene_id:06d}/`` (ids 1, 2, ... in scene-name
order) with ``rgb/`` (our PNGs as they are), ``depth/`` (our uint16 millimetres,
``depth_scale`` 1), ``mask_visib/`` (from the instance masks), ``scene_camera.json``
(``cam_K``, ``depth_scale``, ``cam_R_w2c``/``cam_t_w2c``), ``scene_gt.json`` and
``scene_gt_info.json`` (``bbox_visib``, ``px_count_visib``, ``px_count_valid``). Each
object name gets an integer ``obj_id``; ``models/`` holds ``models_info.json`` (BOP's
fields plus our ``name`` and ``category``) and one box model per object (the simulated
bounding box, in millimetres). Scenes are written into a temporary folder and renamed.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from cadon_viz.bop import format, ply
from cadon_viz.data import layout
from cadon_viz.data.errors import DatasetError
from cadon_viz.data.files import atomic_write_text
from cadon_viz.data.scene import Dataset, Scene
from cadon_viz.errors import OptionError, writable_dir
from cadon_viz.geometry import depth_to_points, invert_transform, transform_points

TMP_DIR = ".export-bop.tmp"
MIN_HALF_M = 0.005  # a box model is at least 1 cm wide


def object_poses(scene: Scene) -> dict[int, np.ndarray]:
    """``{instance_id: T_world_object}`` from ``scene.yaml``'s simulation ground truth.

    Raises:
        DatasetError: naming ``scene.yaml`` when an instance has no pose.
    """
    path = layout.scene_meta_path(scene.path)
    objects = (scene.meta.ground_truth or {}).get("objects") or {}
    out = {}
    for info in scene.meta.objects:
        entry = objects.get(info.instance_id) or objects.get(str(info.instance_id)) or {}
        if "T_world_object" not in entry:
            raise DatasetError(path, f"instance {info.instance_id} has no ground_truth pose "
                                     f"(objects.{info.instance_id}.T_world_object); export-bop "
                                     f"needs simulated ground truth")
        out[info.instance_id] = np.asarray(entry["T_world_object"], dtype=np.float64)
    return out


def object_name(scene: Scene, instance_id: int) -> str:
    info = next(o for o in scene.meta.objects if o.instance_id == instance_id)
    return info.object or f"{scene.name}_{instance_id}"


def observed_half_size(scene: Scene, instance_id: int, T_world_object: np.ndarray) -> np.ndarray:
    """Half extents of the object's observed surface points, in its frame (metres)."""
    half = np.zeros(3)
    T_ow = invert_transform(T_world_object)
    for frame in scene.frames:
        points = depth_to_points(frame.depth(), frame.K, frame.T_world_camera)
        hit = (frame.instance_mask() == instance_id) & (frame.depth() > 0)
        if hit.any():
            local = transform_points(T_ow, points[hit.reshape(-1)])
            half = np.maximum(half, np.abs(local).max(axis=0))
    return half


def catalogue(scenes: list[Scene]) -> dict[str, dict[str, Any]]:
    """Object name -> ``obj_id``, ``category`` and ``half`` (metres), ids in name order."""
    found: dict[str, dict[str, Any]] = {}
    for scene in scenes:
        truth = (scene.meta.ground_truth or {}).get("objects") or {}
        poses = object_poses(scene)
        for info in scene.meta.objects:
            name = object_name(scene, info.instance_id)
            entry = found.setdefault(name, {"category": info.category, "half": np.zeros(3)})
            known = (truth.get(info.instance_id) or truth.get(str(info.instance_id)) or {})
            half = (np.asarray(known["half_size"], float) if "half_size" in known
                    else observed_half_size(scene, info.instance_id, poses[info.instance_id]))
            entry["half"] = np.maximum(entry["half"], half)
    for i, name in enumerate(sorted(found), start=1):
        found[name]["obj_id"] = i
        found[name]["half"] = np.maximum(found[name]["half"], MIN_HALF_M)
    return found


def models_info(objects: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """``models_info.json`` content (millimetres)."""
    out = {}
    for name, o in sorted(objects.items(), key=lambda kv: kv[1]["obj_id"]):
        h = o["half"] * format.MM_PER_M
        entry: dict[str, Any] = {"diameter": float(2 * np.linalg.norm(h)),
                                 "min_x": -h[0], "min_y": -h[1], "min_z": -h[2],
                                 "size_x": 2 * h[0], "size_y": 2 * h[1], "size_z": 2 * h[2],
                                 "name": name}
        if o["category"] is not None:
            entry["category"] = o["category"]
        out[str(o["obj_id"])] = {k: (float(v) if isinstance(v, np.floating) else v)
                                 for k, v in entry.items()}
    return out


def _rows(R: np.ndarray) -> list[float]:
    return [float(x) for x in np.asarray(R).ravel()]


def camera_entry(K: np.ndarray, T_world_camera: np.ndarray) -> dict[str, Any]:
    T_cw = invert_transform(T_world_camera)
    return {"cam_K": _rows(K), "depth_scale": 1.0, "cam_R_w2c": _rows(T_cw[:3, :3]),
            "cam_t_w2c": _rows(T_cw[:3, 3] * format.MM_PER_M)}


def gt_entry(obj_id: int, T_camera_object: np.ndarray) -> dict[str, Any]:
    return {"cam_R_m2c": _rows(T_camera_object[:3, :3]),
            "cam_t_m2c": _rows(T_camera_object[:3, 3] * format.MM_PER_M), "obj_id": obj_id}


def gt_info_entry(visible: np.ndarray, depth_valid: np.ndarray) -> dict[str, Any]:
    rows, cols = np.nonzero(visible)
    bbox = ([int(cols.min()), int(rows.min()), int(cols.max() - cols.min() + 1),
             int(rows.max() - rows.min() + 1)] if rows.size else [-1, -1, -1, -1])
    return {"bbox_visib": bbox, "px_count_visib": int(rows.size),
            "px_count_valid": int((visible & depth_valid).sum())}


def _write_json(path: Path, data: Any) -> None:
    atomic_write_text(path, json.dumps(data, indent=2))


def write_scene(scene: Scene, objects: dict[str, dict[str, Any]], dst: Path) -> int:
    """Writes one scene's BOP folder into ``dst``; returns its frame count."""
    import cv2

    for sub in ("rgb", "depth", "mask_visib"):
        (dst / sub).mkdir(parents=True, exist_ok=True)
    poses = object_poses(scene)
    order = sorted(poses)
    ids = {iid: objects[object_name(scene, iid)]["obj_id"] for iid in order}
    cameras, gts, infos = {}, {}, {}
    for frame in scene.frames:
        im = frame.index
        (dst / "rgb" / f"{im:06d}.png").write_bytes(frame.rgb_path.read_bytes())
        (dst / "depth" / f"{im:06d}.png").write_bytes(frame.depth_path.read_bytes())
        instance, valid = frame.instance_mask(), frame.depth() > 0
        T_cw = invert_transform(frame.T_world_camera)
        cameras[str(im)] = camera_entry(frame.K, frame.T_world_camera)
        gts[str(im)], infos[str(im)] = [], []
        for gt_idx, iid in enumerate(order):
            visible = instance == iid
            ok, buf = cv2.imencode(".png", visible.astype(np.uint8) * 255)
            (dst / "mask_visib" / f"{im:06d}_{gt_idx:06d}.png").write_bytes(buf.tobytes())
            gts[str(im)].append(gt_entry(ids[iid], T_cw @ poses[iid]))
            infos[str(im)].append(gt_info_entry(visible, valid))
    _write_json(format.scene_camera_path(dst), cameras)
    _write_json(format.scene_gt_path(dst), gts)
    _write_json(format.scene_gt_info_path(dst), infos)
    return len(scene.frames)


def export_bop(dataset: Path, out: Path, split: str = "test", force: bool = False,
               progress: bool = True) -> dict[str, Any]:
    """Writes every scene of a dataset with simulated ground truth as a BOP split.

    Returns:
        ``{"scenes": {scene_id: scene name}, "frames": count, "objects": count}``.

    Raises:
        DatasetError: for a scene without object poses (naming its ``scene.yaml``).
        OptionError: when a scene folder exists already and ``force`` is not set.
    """
    from tqdm import tqdm

    ds = Dataset.open(dataset)
    scenes = [s for s in ds.scenes if len(s) > 0]
    if not scenes:
        raise DatasetError(ds.root, "no scene has a frame; nothing to export")
    objects = catalogue(scenes)
    out = writable_dir(out)
    target = format.split_dir(out, split)
    taken = [i for i in range(1, len(scenes) + 1) if format.scene_dir(out, split, i).exists()]
    if taken and not force:
        raise OptionError("--out", f"{format.scene_dir(out, split, taken[0])} exists already; "
                                   f"pass --force to replace it")
    for o in objects.values():
        atomic_write_text(format.model_path(out, o["obj_id"]),
                                 ply.ply_text(*ply.box_mesh(o["half"] * format.MM_PER_M)))
    _write_json(format.models_info_path(out), models_info(objects))
    K, width, height = scenes[0].camera
    _write_json(out / "camera.json", {"cx": K[0, 2], "cy": K[1, 2], "fx": K[0, 0],
                                      "fy": K[1, 1], "width": width, "height": height,
                                      "depth_scale": 1.0})
    tmp_root = target / TMP_DIR
    tmp_root.mkdir(parents=True, exist_ok=True)
    names, frames = {}, 0
    try:
        for scene_id, scene in enumerate(tqdm(scenes, desc="export-bop", unit="scene",
                                              disable=not progress), start=1):
            tmp = Path(tempfile.mkdtemp(dir=tmp_root, prefix=f"{scene_id:06d}."))
            try:
                frames += write_scene(scene, objects, tmp)
                final = format.scene_dir(out, split, scene_id)
                if final.exists():
                    shutil.rmtree(final)
                os.replace(tmp, final)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
            names[scene_id] = scene.name
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    return {"scenes": names, "frames": frames, "objects": len(objects)}
