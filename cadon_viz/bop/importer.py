"""``import-bop``: BOP scenes as multi-object scenes of the Dense Object Nets layout.

Every scene's JSON is read and validated before any image is converted; each scene
is then written into a temporary folder under ``<out>/.import-bop.tmp`` and renamed
into place once complete, so a failure leaves no half-written scene. Frames are
converted on a small thread pool (PNG coding and numpy release the GIL).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from cadon_viz.bop import convert, format, ply
from cadon_viz.data import layout
from cadon_viz.data.errors import DatasetError
from cadon_viz.data.files import atomic_write_text, atomic_write_yaml
from cadon_viz.data.scene import ObjectInfo, SceneMeta, evenly_spaced
from cadon_viz.data.scene_files import (
    DEPTH_SCALE,
    PROJECTED_KEYPOINTS_FORMAT,
    pose_entry_text,
    write_camera_info,
)
from cadon_viz.errors import OptionError, writable_dir

TMP_DIR = ".import-bop.tmp"


@dataclass(frozen=True)
class ImportOptions:
    """What ``import-bop`` converts and how.

    Attributes:
        split: Split folder of the BOP root (``test``, ``train_pbr``, ...).
        scenes: Scene ids to import (None: every scene of the split).
        categories: A yaml ``categories: {name: [obj ids]}`` (objects left out are
            distractors); None uses ``models_info.json`` (each object its own category).
        every: Keep every N-th image of a scene.
        max_frames: Then keep at most this many, evenly spread (None: all).
        keypoints: Farthest-point keypoints per object model.
        force: Replace output scenes that exist already.
        workers: Threads converting frames.
        progress: Show a tqdm bar.
    """

    split: str = "test"
    scenes: tuple[int, ...] | None = None
    categories: Path | None = None
    every: int = 1
    max_frames: int | None = None
    keypoints: int = 8
    force: bool = False
    workers: int = 2
    progress: bool = True


@dataclass(frozen=True, eq=False)
class ScenePlan:
    """One BOP scene, parsed and validated, ready to convert."""

    scene_id: int
    folder: Path
    name: str
    images: tuple[int, ...]
    K: np.ndarray
    depth_scale: dict[int, float]
    T_world_camera: dict[int, np.ndarray]
    gts: dict[int, tuple[format.BopGt, ...]]
    instances: dict[convert.InstanceKey, int]
    T_world_object: dict[convert.InstanceKey, np.ndarray]
    derived_poses: bool


@dataclass(eq=False)
class ObjectCatalogue:
    """Names, categories and (lazily) keypoints of a BOP root's object models."""

    root: Path
    models: dict[int, format.ModelInfo]
    category: dict[int, str | None]
    keypoints: int
    _points: dict[int, np.ndarray] = field(default_factory=dict)

    def points(self, obj_id: int) -> np.ndarray:
        """Farthest-point keypoints of the model, in metres (read once)."""
        if obj_id not in self._points:
            vertices = ply.read_ply_vertices(format.model_path(self.root, obj_id))
            self._points[obj_id] = convert.farthest_points(vertices / format.MM_PER_M,
                                                           self.keypoints)
        return self._points[obj_id]

    def members(self, category: str) -> list[int]:
        return sorted(i for i, c in self.category.items() if c == category)

    def names(self, obj_id: int) -> list[str]:
        cat = self.category[obj_id]
        shared = cat is not None and len(self.members(cat)) > 1
        return convert.keypoint_names(len(self.points(obj_id)), self.models[obj_id].name, shared)

    def category_keypoints(self, category: str) -> dict[str, list[float]]:
        """Keypoint name -> model point (metres) over every object of the category."""
        out: dict[str, list[float]] = {}
        for obj_id in self.members(category):
            for name, p in zip(self.names(obj_id), self.points(obj_id), strict=True):
                out[name] = [round(float(x), 6) for x in p]
        return out


def load_catalogue(root: Path, categories: Path | None, keypoints: int) -> ObjectCatalogue:
    """Reads ``models_info.json`` (and the category file) of a BOP root."""
    path = format.models_info_path(root)
    models = format.parse_models_info(format.read_json(path), path)
    if categories is not None:
        listed = format.read_categories(categories, set(models))
        category = {i: listed.get(i) for i in models}
    elif any(m.category for m in models.values()):
        category = {i: m.category for i, m in models.items()}
    else:
        category = {i: m.name for i, m in models.items()}
    return ObjectCatalogue(Path(root), models, category, keypoints)


def select_images(ids: list[int], every: int, max_frames: int | None) -> list[int]:
    """Every ``every``-th image id, then at most ``max_frames`` of them evenly spread."""
    return evenly_spaced(sorted(ids)[::every], max_frames)


def plan_scene(root: Path, split: str, scene_id: int, known: set[int], every: int,
               max_frames: int | None) -> ScenePlan:
    """Reads and validates one scene's JSON files.

    Raises:
        DatasetError: naming the JSON file at fault.
    """
    folder = format.scene_dir(root, split, scene_id)
    cam_file, gt_file = format.scene_camera_path(folder), format.scene_gt_path(folder)
    cameras = format.parse_scene_camera(format.read_json(cam_file), cam_file)
    all_gts = format.parse_scene_gt(format.read_json(gt_file), gt_file, known)
    images = select_images(list(cameras), every, max_frames)
    missing = [i for i in images if i not in all_gts]
    if missing:
        raise DatasetError(gt_file, f"images {missing[:5]} of scene_camera.json have no entry")
    K = cameras[images[0]].K
    for i in images:
        if not np.allclose(cameras[i].K, K, rtol=1e-6, atol=1e-6):
            raise DatasetError(cam_file, f"image {i}: cam_K differs from image {images[0]}'s; "
                                         f"a scene of the layout has one camera")
    gts = {i: all_gts[i] for i in images}
    derived = cameras[images[0]].T_world_camera is None
    if derived:
        try:
            poses, world = convert.derive_camera_poses(gts)
        except ValueError as e:
            raise DatasetError(gt_file, str(e)) from None
    else:
        poses = {i: cameras[i].T_world_camera for i in images}
        world = convert.world_object_poses(poses, gts)
    return ScenePlan(scene_id, folder, f"{split}_{scene_id:06d}", tuple(images), K,
                     {i: cameras[i].depth_scale for i in images}, poses, gts,
                     convert.assign_instances(gts), world, derived)


# --------------------------------------------------------------------------- images


def _read_bytes(path: Path) -> np.ndarray:
    if not path.is_file():
        raise DatasetError(path, "file is missing")
    data = np.fromfile(path, dtype=np.uint8)
    if data.size == 0:
        raise DatasetError(path, "file is empty")
    return data


def _decode(path: Path, data: np.ndarray) -> np.ndarray:
    image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
    if image is None:
        raise DatasetError(path, "not a readable image (corrupt or truncated)")
    return image


def _encode(image: np.ndarray) -> bytes:
    return cv2.imencode(".png", image)[1].tobytes()


def _size_check(path: Path, image: np.ndarray, width: int, height: int, what: str) -> None:
    if image.shape[:2] != (height, width):
        raise DatasetError(path, f"{what} is {image.shape[1]}x{image.shape[0]}, but the scene's "
                                 f"rgb images are {width}x{height}")


def image_size(plan: ScenePlan) -> tuple[int, int]:
    """``(width, height)`` of the scene's first rgb image."""
    path = format.rgb_path(plan.folder, plan.images[0])
    if path.suffix == ".png":
        width, height, _, _ = format.png_size(path)
        return width, height
    image = _decode(path, _read_bytes(path))
    return image.shape[1], image.shape[0]


def rgb_png(path: Path, width: int, height: int) -> bytes:
    """The layout's rgb PNG bytes for a BOP colour image (an 8-bit RGB PNG as it is)."""
    data = _read_bytes(path)
    image = _decode(path, data)
    if image.dtype != np.uint8:
        raise DatasetError(path, f"colour image must be 8-bit, found {image.dtype}")
    _size_check(path, image, width, height, "image")
    if image.ndim == 3 and image.shape[2] == 3 and path.suffix == ".png":
        return data.tobytes()
    if image.ndim == 2:
        image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    return _encode(image[:, :, :3])


def depth_mm(path: Path, depth_scale: float, width: int, height: int) -> tuple[np.ndarray, bytes]:
    """Depth in uint16 millimetres and its PNG bytes."""
    data = _read_bytes(path)
    raw = _decode(path, data)
    if raw.ndim != 2 or raw.dtype != np.uint16:
        raise DatasetError(path, f"depth must be a one-channel 16-bit PNG, found {raw.dtype} "
                                 f"with shape {raw.shape}")
    _size_check(path, raw, width, height, "depth image")
    if depth_scale == 1.0:
        return raw, data.tobytes()
    mm = convert.depth_to_mm(raw, depth_scale)
    return mm, _encode(mm)


def visible_mask(path: Path, width: int, height: int) -> np.ndarray:
    """A ``mask_visib`` PNG as a bool image."""
    if not path.is_file():
        raise DatasetError(path, "mask_visib file is missing (every entry of scene_gt.json "
                                 "needs its visible mask)")
    mask = _decode(path, _read_bytes(path))
    if mask.ndim == 3:
        mask = mask[:, :, 0]
    _size_check(path, mask, width, height, "mask")
    return mask > 0


# --------------------------------------------------------------------------- scenes


def convert_frame(plan: ScenePlan, im_id: int, dst: Path, size: tuple[int, int],
                  catalogue: ObjectCatalogue) -> dict[int, dict[str, list]]:
    """Writes one frame's layout files into ``dst`` and returns its keypoints."""
    width, height = size
    rgb = rgb_png(format.rgb_path(plan.folder, im_id), width, height)
    mm, depth_bytes = depth_mm(format.depth_path(plan.folder, im_id), plan.depth_scale[im_id],
                               width, height)
    gts = plan.gts[im_id]
    keys = convert.instance_keys(gts)
    masks = [visible_mask(format.mask_visib_path(plan.folder, im_id, g), width, height)
             for g in range(len(gts))]
    ids = [plan.instances[k] for k in keys]
    instance = convert.instance_mask(masks, ids) if masks else np.zeros((height, width),
                                                                        np.uint16)
    layout.rgb_path(dst, im_id).write_bytes(rgb)
    layout.depth_path(dst, im_id).write_bytes(depth_bytes)
    layout.mask_path(dst, im_id).write_bytes(_encode((instance > 0).astype(np.uint8)))
    layout.instance_mask_path(dst, im_id).write_bytes(_encode(instance))
    depth_m = mm.astype(np.float32) / np.float32(DEPTH_SCALE)  # as read_depth gives it
    out: dict[int, dict[str, list]] = {}
    for key, iid, gt in zip(keys, ids, gts, strict=True):
        if catalogue.category[key[0]] is None:
            continue
        values = convert.project_keypoints(catalogue.points(key[0]), gt.T_camera_object,
                                           plan.K, depth_m, instance, iid)
        out[iid] = dict(zip(catalogue.names(key[0]), values, strict=True))
    return out


def scene_meta(root: Path, split: str, plan: ScenePlan, catalogue: ObjectCatalogue
               ) -> SceneMeta:
    """``scene.yaml`` of an imported scene; the models are referenced, not copied."""
    objects, truth = [], {}
    for key, iid in plan.instances.items():
        info = catalogue.models[key[0]]
        category = catalogue.category[key[0]]
        objects.append(ObjectInfo(iid, info.name, category, category is None))
        truth[iid] = {"obj_id": key[0],
                      "model": str(format.model_path(root, key[0]).resolve()),
                      "T_world_object": np.round(plan.T_world_object[key], 12).tolist()}
    kind = "single_object" if len(plan.instances) == 1 else "multi_object"
    gt = {"source": "bop", "bop_root": str(Path(root).resolve()), "split": split,
          "scene_id": plan.scene_id, "frames": len(plan.images),
          "camera_poses": "from object poses" if plan.derived_poses else "cam_R_w2c/cam_t_w2c",
          "keypoints": str(layout.projected_keypoints_path(Path(".")).as_posix()), "objects": truth}
    return SceneMeta(kind=kind, objects=tuple(objects), ground_truth=gt,
                     split="train" if split.startswith("train") else "test")


def _link_models(dst: Path, root: Path, obj_ids: set[int]) -> None:
    folder = dst / "processed" / "models"
    folder.mkdir(parents=True, exist_ok=True)
    for obj_id in sorted(obj_ids):
        target = format.model_path(root, obj_id).resolve()
        if not target.is_file():
            raise DatasetError(target, "model file is missing")
        (folder / target.name).symlink_to(target)


def write_scene(root: Path, split: str, plan: ScenePlan, catalogue: ObjectCatalogue,
                dst: Path, pool: ThreadPoolExecutor, on_frame: Callable[[], None]) -> None:
    """Writes a whole converted scene into the (empty) folder ``dst``."""
    for d in (layout.images_dir(dst), layout.masks_dir(dst), layout.ground_truth_dir(dst)):
        d.mkdir(parents=True, exist_ok=True)
    size = image_size(plan)
    keypoints: dict[int, Any] = {}
    jobs = [pool.submit(convert_frame, plan, i, dst, size, catalogue) for i in plan.images]
    try:
        for im_id, job in zip(plan.images, jobs, strict=True):
            keypoints[im_id] = job.result()
            on_frame()
    finally:  # on a failure: nothing still writes into dst once this returns
        for job in jobs:
            job.cancel()
        wait(jobs)
    meta = scene_meta(root, split, plan, catalogue)
    cats = sorted({o.category for o in meta.objects if o.category is not None})
    atomic_write_yaml(layout.projected_keypoints_path(dst), {
        "format": PROJECTED_KEYPOINTS_FORMAT,
        "source": "farthest points of each BOP model, visible by depth test "
                  f"({convert.VISIBILITY_TOL_M * 1000:g} mm) within the visible mask",
        "categories": {c: catalogue.category_keypoints(c) for c in cats},
        "instances": {o.instance_id: {"object": o.object, "category": o.category}
                      for o in meta.objects if o.category is not None},
        "frames": keypoints,
    })
    _link_models(dst, root, {k[0] for k in plan.instances})
    write_camera_info(layout.camera_info_path(dst), plan.K, *size)
    atomic_write_text(layout.pose_data_path(dst), "".join(
        pose_entry_text(i, plan.T_world_camera[i]) for i in plan.images))
    atomic_write_yaml(layout.scene_meta_path(dst), meta.to_dict())


def _replace_dir(tmp: Path, final: Path) -> None:
    """Renames ``tmp`` to ``final``, moving an old ``final`` aside first."""
    old = None
    if final.exists():
        old = Path(tempfile.mkdtemp(dir=tmp.parent, prefix=f"{final.name}.old."))
        os.replace(final, old / final.name)
    os.replace(tmp, final)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def import_bop(root: Path, out: Path, options: ImportOptions = ImportOptions()) -> dict:
    """Converts the scenes of one split of a BOP root into ``out``.

    Returns:
        ``{"scenes": [names], "frames": count}``.

    Raises:
        DatasetError: naming the BOP file that cannot be read.
        OptionError: for an option out of range or scenes that exist without ``force``.
    """
    from tqdm import tqdm

    root, out = Path(root), Path(out)
    if options.every < 1:
        raise OptionError("--every", f"must be at least 1, got {options.every}")
    if options.max_frames is not None and options.max_frames < 1:
        raise OptionError("--max-frames", f"must be at least 1, got {options.max_frames}")
    if options.keypoints < 1:
        raise OptionError("--keypoints", f"must be at least 1, got {options.keypoints}")
    available = format.scene_ids(root, options.split)
    wanted = list(options.scenes) if options.scenes else available
    unknown = [s for s in wanted if s not in available]
    if unknown:
        where = format.split_dir(root, options.split)
        raise OptionError("--scenes", f"no scene {unknown[0]} in {where} (have {available[:10]})")
    catalogue = load_catalogue(root, options.categories, options.keypoints)
    plans = [plan_scene(root, options.split, s, set(catalogue.models), options.every,
                        options.max_frames) for s in wanted]
    writable_dir(out)
    existing = [p.name for p in plans if (out / p.name).exists()]
    if existing and not options.force:
        raise OptionError("--out", f"{out / existing[0]} exists already ({len(existing)} "
                                   f"scene(s)); pass --force to replace them")
    tmp_root = out / TMP_DIR
    tmp_root.mkdir(exist_ok=True)
    total = sum(len(p.images) for p in plans)
    try:
        with tqdm(total=total, desc="import-bop", unit="frame", disable=not options.progress
                  ) as bar, ThreadPoolExecutor(max(1, options.workers)) as pool:
            for plan in plans:
                tmp = Path(tempfile.mkdtemp(dir=tmp_root, prefix=f"{plan.name}."))
                try:
                    write_scene(root, options.split, plan, catalogue, tmp, pool,
                                lambda: bar.update(1))
                    _replace_dir(tmp, out / plan.name)
                finally:
                    shutil.rmtree(tmp, ignore_errors=True)
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    return {"scenes": [p.name for p in plans], "frames": total}
