"""Scene plans and their capture: single-object sequences, clutter scenes, ground truth.

A :class:`ScenePlan` is drawn from a random generator seeded by (dataset seed,
scene index) only, and every frame is rendered from the world state the plan
fixes, so a scene comes out the same whether it is written in one go or
resumed after a kill. Frames are committed by
:class:`cadon_viz.data.SceneWriter`; committed frames are skipped on resume.

Keypoint file (``layout.projected_keypoints_path(scene)``, yaml, written atomically once
every frame is committed)::

    format: cadon_viz.sim.keypoints/1
    categories:                  # category -> keypoint -> canonical [x, y, z]
      can: {top_rim_front: [1.0, 0.0, 1.0], ...}
    instances:                   # instance id -> labels
      1: {object: can_01, category: can}
    frames:                      # frame index -> instance id -> keypoint
      0:
        1: {top_rim_front: [u, v, z, visible], ...}

``u, v`` are pixel coordinates (``cadon_viz.geometry`` convention), ``z`` the
keypoint's depth in the camera, ``visible`` whether the depth image confirms it
(:func:`cadon_viz.geometry.visible_in`) and the pixel belongs to the instance.
Depth used for visibility is the millimetre depth as written to disk.
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cadon_viz.data import ObjectInfo, SceneMeta, SceneWriter, layout
from cadon_viz.data.errors import DatasetError
from cadon_viz.data.files import atomic_write_yaml, read_yaml
from cadon_viz.data.scene_files import (
    PROJECTED_KEYPOINTS_FORMAT,
    read_depth,
    read_instance_mask,
    read_pose_data,
)
from cadon_viz.sim import maths
from cadon_viz.sim.objects import ObjectAsset, ObjectSet
from cadon_viz.sim.truth import FrameTruth, RenderedFrame
from cadon_viz.sim.workers import FrameWorkers
from cadon_viz.sim.world import World

IN_FLIGHT = 2  # frames handed to the workers and not yet committed


@dataclass(frozen=True, eq=False)
class Placement:
    """An object instance in a scene."""

    instance_id: int
    asset: ObjectAsset
    T_world_object: np.ndarray


@dataclass(frozen=True, eq=False)
class ScenePlan:
    """Everything random about one scene, fixed before anything is rendered.

    Attributes:
        name: Scene folder name.
        kind: ``single_object`` or ``multi_object``.
        placements: Instances and their poses.
        candidates: Desired camera poses, tried in order; unreachable ones skipped.
        frames: Number of frames wanted.
        light: Light direction.
        table_rgba: Table tint.
        split: ``train`` or ``test`` (written to ``scene.yaml``).
    """

    name: str
    kind: str
    placements: tuple[Placement, ...]
    candidates: tuple[np.ndarray, ...]
    frames: int
    light: tuple[float, float, float]
    table_rgba: tuple[float, float, float, float]
    split: str = "train"


def _rest_rotation(rng: np.random.Generator, objects: ObjectSet, asset: ObjectAsset) -> np.ndarray:
    if asset.category is None:
        rest = np.eye(3)
    else:
        options = objects.categories[asset.category].rest_poses
        weights = np.array([w for _, w in options])
        rest = options[rng.choice(len(options), p=weights / weights.sum())][0]
    return maths.rot_z(rng.uniform(-np.pi, np.pi)) @ rest


def _extent(vertices: np.ndarray) -> float:
    return float(np.ptp(vertices, axis=0).max())


def _looks(rng: np.random.Generator) -> tuple[tuple, tuple]:
    az, el = rng.uniform(-np.pi, np.pi), rng.uniform(np.deg2rad(35), np.deg2rad(80))
    light = (float(np.cos(el) * np.cos(az)), float(np.cos(el) * np.sin(az)), float(np.sin(el)))
    tint = tuple(float(x) for x in rng.uniform(0.75, 1.0, size=3)) + (1.0,)
    return light, tint


def plan_sequence(name: str, asset: ObjectAsset, objects: ObjectSet, frames: int,
                  rng: np.random.Generator, table_z: float, azimuth_center: float,
                  split: str = "train", vertices: np.ndarray | None = None) -> ScenePlan:
    """One instance in a random resting pose, cameras on a hemisphere around it.

    Args:
        vertices: The object's ``(N, 3)`` vertices where ``asset.vertices`` has none (a
            URDF's bounding-box corners); default ``asset.vertices``.
    """
    verts = asset.vertices if vertices is None else vertices
    R = _rest_rotation(rng, objects, asset)
    xy = rng.uniform(-0.05, 0.05, size=2)
    T = maths.resting_pose(verts, R, xy, table_z)
    e = _extent(verts)
    target = T[:3, 3]
    candidates = maths.hemisphere_viewpoints(
        rng, target, 6 * frames, (max(0.22, 1.5 * e), max(0.34, 2.4 * e)), (20.0, 80.0),
        azimuth_center, 230.0,
    )
    light, tint = _looks(rng)
    return ScenePlan(name, "single_object", (Placement(1, asset, T),), tuple(candidates), frames,
                     light, tint, split)


def plan_clutter(name: str, objects: ObjectSet, n_objects: int, n_distractors: int, frames: int,
                 rng: np.random.Generator, table_z: float, azimuth_center: float,
                 vertices_of, split: str = "test") -> ScenePlan:
    """Several instances of different categories plus distractors, packed closely.

    Args:
        vertices_of: ``asset -> (N, 3)`` vertices (bounding-box corners for URDFs).
        split: ``test`` (the evaluation's clutter scenes) or ``train`` (multi-object
            training scenes; ``objects`` then holds the training instances only).
    """
    by_cat = {c: v for c, v in objects.by_category().items() if v}
    cats = list(by_cat)
    chosen = []
    for i in range(n_objects):
        if i % len(cats) == 0:
            rng.shuffle(cats)
        pool = by_cat[cats[i % len(cats)]]
        chosen.append(pool[rng.integers(len(pool))])
    if objects.distractors:
        chosen += [objects.distractors[rng.integers(len(objects.distractors))]
                   for _ in range(n_distractors)]
    placements, circles = [], []
    for asset in chosen:
        verts = vertices_of(asset)
        for attempt in range(200):  # the area grows until everything fits
            R = _rest_rotation(rng, objects, asset)
            radius = maths.footprint_radius(verts, R)
            xy = rng.uniform(-1, 1, size=2) * (0.12 + 0.16 * attempt / 200)
            if all(np.linalg.norm(xy - c) > radius + r + 0.005 for c, r in circles):
                break
        else:
            continue  # no room left for this one
        circles.append((xy, radius))
        T = maths.resting_pose(verts, R, xy, table_z)
        placements.append(Placement(len(placements) + 1, asset, T))
    centre = np.mean([p.T_world_object[:3, 3] for p in placements], axis=0)
    candidates = maths.hemisphere_viewpoints(
        rng, centre, 6 * frames, (0.45, 0.7), (25.0, 75.0), azimuth_center, 200.0,
        target_jitter=0.03,
    )
    light, tint = _looks(rng)
    return ScenePlan(name, "multi_object", tuple(placements), tuple(candidates), frames, light,
                     tint, split)


# --------------------------------------------------------------------------- capture


@dataclass(frozen=True)
class CameraSpec:
    """Image size and intrinsics of the hand camera."""

    K: np.ndarray
    width: int
    height: int


def _meta(plan: ScenePlan, n_frames: int, renderer: str, extra: dict[str, Any]) -> SceneMeta:
    infos, gt_objects = [], {}
    for p in plan.placements:
        a = p.asset
        infos.append(ObjectInfo(p.instance_id, a.name, a.category, a.category is None))
        entry: dict[str, Any] = {"T_world_object": np.round(p.T_world_object, 12).tolist()}
        if a.category is not None:
            entry["half_size"] = [float(x) for x in a.half_size]
            entry["size"] = [float(2 * x) for x in a.half_size]
        gt_objects[p.instance_id] = entry
    gt = {
        **extra,
        "frames": int(n_frames),
        "renderer": renderer,
        "canonical": "object-frame point / half_size; object frame centred on its bounding box",
        "keypoints": str(layout.projected_keypoints_path(Path(".")).as_posix()),
        "objects": gt_objects,
    }
    return SceneMeta(kind=plan.kind, objects=tuple(infos), ground_truth=gt, split=plan.split)


def committed_frames(scene_dir: Path) -> int:
    """Frames a scene folder has committed so far (0 for none or an unreadable list)."""
    pose_file = layout.pose_data_path(scene_dir)
    if not pose_file.is_file():
        return 0
    try:
        return len(read_pose_data(pose_file))
    except DatasetError:
        return 0


def scene_complete(scene_dir: Path) -> bool:
    """Whether a generated scene has every planned frame and its keypoint file."""
    meta_file = layout.scene_meta_path(scene_dir)
    kp_file = layout.projected_keypoints_path(scene_dir)
    pose_file = layout.pose_data_path(scene_dir)
    if not (meta_file.is_file() and kp_file.is_file() and pose_file.is_file()):
        return False
    try:
        wanted = int(read_yaml(meta_file)["ground_truth"]["frames"])
        have = len(read_pose_data(pose_file))
        kp_frames = len(read_yaml(kp_file)["frames"])
    except (KeyError, TypeError, ValueError, DatasetError):
        return False
    return have == wanted == kp_frames


def capture_scene(world: World, plan: ScenePlan, objects: ObjectSet, scene_dir: Path,
                  camera: CameraSpec, extra_meta: dict[str, Any] | None = None,
                  on_frame=None, workers: FrameWorkers | None = None) -> int:
    """Renders and writes one scene, skipping frames already committed.

    Args:
        world: The pybullet world (reset here).
        plan: What to capture.
        objects: The object set (for categories and keypoints).
        scene_dir: Output scene folder.
        camera: Intrinsics and image size.
        extra_meta: Merged into ``scene.yaml``'s ground truth (e.g. generator settings).
        on_frame: Called once per frame written or found done.
        workers: Where ground truth is computed and files are written while the next
            frame renders, and the viewpoints' inverse kinematics runs ahead
            (:class:`cadon_viz.sim.workers.FrameWorkers`); None does all of it in this
            thread, one frame at a time.

    Returns:
        Number of frames in the scene.
    """
    world.reset(plan.table_rgba)
    bodies = {world.add_object(p.asset, p.T_world_object): p.instance_id
              for p in plan.placements}

    # the planned frame count until the last candidate is tried (scene_complete reads it)
    writer = SceneWriter(scene_dir, camera.K, camera.width, camera.height,
                         _meta(plan, plan.frames, world.renderer, extra_meta or {}))
    truth = FrameTruth.create(plan.placements, bodies, objects.categories)
    done = writer.done
    keypoints: dict[int, Any] = {}
    kp_file = layout.projected_keypoints_path(scene_dir)
    if kp_file.is_file() and done:
        old = read_yaml(kp_file)
        keypoints = {int(k): v for k, v in (old.get("frames") or {}).items() if int(k) in done}
    inline = FrameWorkers(0)
    local = inline if workers is None else workers
    pending: deque[tuple[int, np.ndarray, Future]] = deque()

    def commit_oldest() -> None:
        index, T_cam, future = pending.popleft()
        keypoints[index] = future.result()
        writer.commit(index, T_cam)  # only once the frame's files are on disk
        if on_frame:
            on_frame()

    n_frames = 0
    try:
        for index, (T_cam, q) in enumerate(local.views(world, plan.candidates, plan.frames)):
            n_frames = index + 1
            if index in done:
                if index not in keypoints:  # committed just before a kill: rebuild from disk
                    depth_q = read_depth(layout.depth_path(scene_dir, index))
                    ids = read_instance_mask(layout.instance_mask_path(scene_dir, index))
                    keypoints[index] = truth.frame_keypoints(camera.K, T_cam, depth_q, ids)
                if on_frame:
                    on_frame()
                continue
            world.set_arm(q)
            rgb, depth, seg = world.render(T_cam, camera.K, camera.width, camera.height,
                                           plan.light)
            while len(pending) >= IN_FLIGHT:
                commit_oldest()
            frame = RenderedFrame(Path(scene_dir), index, rgb, depth, seg, T_cam, camera.K)
            # The last frame is done here, beside the worker's last ones: the render loop
            # would only wait for them otherwise (the same files either way).
            last = index == plan.frames - 1 and local is not inline
            pending.append((index, T_cam, (inline if last else local).submit(frame, truth)))
        while pending:
            commit_oldest()
    finally:
        for _, _, future in pending:  # a failure: frames not committed are redone on resume
            future.cancel()
    if n_frames != plan.frames:  # fewer viewpoints were reachable than planned
        writer.write_meta(_meta(plan, n_frames, world.renderer, extra_meta or {}))
    atomic_write_yaml(kp_file, {
        "format": PROJECTED_KEYPOINTS_FORMAT,
        "categories": {c.name: {k: list(v) for k, v in c.keypoints.items()}
                       for c in objects.categories.values()
                       if any(p.asset.category == c.name for p in plan.placements)},
        "instances": {p.instance_id: {"object": p.asset.name, "category": p.asset.category}
                      for p in plan.placements if p.asset.category is not None},
        "frames": {i: keypoints[i] for i in sorted(keypoints)},
    })
    return n_frames
