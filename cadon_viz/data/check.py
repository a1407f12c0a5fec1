"""``cadon-viz check``: walk a dataset and report every problem with its file."""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cadon_viz.data import layout
from cadon_viz.data.errors import DatasetError, Problem
from cadon_viz.data.scene import Dataset, Scene

_FRAME_FILE = re.compile(r"^(\d+)_(rgb|depth)\.png$")


def _try(problems: list[Problem], fn: Callable[[], object]) -> object | None:
    try:
        return fn()
    except DatasetError as e:
        problems.extend(e.problems)
        return None


def check_scene(scene: Scene) -> list[Problem]:
    """Every problem in one scene folder (empty when the scene is fine)."""
    problems: list[Problem] = []
    d = scene.path
    meta_file = layout.scene_meta_path(d)
    if meta_file.is_file():
        _try(problems, lambda: scene.meta)
    camera = _try(problems, lambda: layout.read_camera_info(layout.camera_info_path(d)))
    poses = _try(problems, lambda: layout.read_pose_data(layout.pose_data_path(d)))
    if not isinstance(poses, dict):
        return problems
    if not poses:
        problems.append(Problem(layout.pose_data_path(d), "lists no frame: the scene is empty"))

    images = layout.images_dir(d)
    on_disk = {
        int(m.group(1))
        for p in images.glob("*_rgb.png")
        if (m := _FRAME_FILE.match(p.name))
    }
    for index in sorted(on_disk - set(poses)):
        problems.append(
            Problem(layout.rgb_path(d, index), "frame is on disk but not listed in pose_data.yaml")
        )
    width = height = None
    if camera is not None:
        _, width, height = camera  # type: ignore[misc]
    for index in poses:
        problems.extend(_check_frame(d, index, width, height))
    return problems


def _check_frame(d: Path, index: int, width: int | None, height: int | None) -> list[Problem]:
    problems: list[Problem] = []
    rgb_file, depth_file, mask_file = (
        layout.rgb_path(d, index),
        layout.depth_path(d, index),
        layout.mask_path(d, index),
    )
    for f in (rgb_file, depth_file, mask_file):
        if not f.is_file():
            problems.append(Problem(f, f"frame {index} is listed in pose_data.yaml but missing"))
    rgb = _try(problems, lambda: layout.read_rgb(rgb_file)) if rgb_file.is_file() else None
    if rgb is not None and _has_alpha(rgb_file):
        problems.append(Problem(rgb_file, "colour image has an alpha channel (RGBA), which is "
                                          "ignored; save it as RGB"))
    depth = _try(problems, lambda: layout.read_depth(depth_file)) if depth_file.is_file() else None
    mask = _try(problems, lambda: layout.read_mask(mask_file)) if mask_file.is_file() else None

    shapes = {f: a.shape[:2] for f, a in ((rgb_file, rgb), (depth_file, depth), (mask_file, mask))
              if isinstance(a, np.ndarray)}
    if width is not None and height is not None:
        for f, shape in shapes.items():
            if shape != (height, width):
                problems.append(
                    Problem(f, f"image is {shape[1]}x{shape[0]}, camera_info.yaml says "
                               f"{width}x{height}")
                )
    if rgb is not None and depth is not None and rgb.shape[:2] != depth.shape[:2]:
        problems.append(
            Problem(depth_file, f"depth is {depth.shape[1]}x{depth.shape[0]} but rgb is "
                                f"{rgb.shape[1]}x{rgb.shape[0]}")
        )
    if isinstance(depth, np.ndarray) and not np.any(depth > 0):
        problems.append(Problem(depth_file, "depth image has no valid pixel (all zero)"))
    if isinstance(mask, np.ndarray) and not mask.any():
        problems.append(Problem(mask_file, "mask is empty (no object pixel)"))
    instance_file = layout.instance_mask_path(d, index)
    if instance_file.is_file():
        _try(problems, lambda: layout.read_instance_mask(instance_file))
    return problems


def _has_alpha(path: Path) -> bool:
    """Whether a PNG stores four channels (its header says so: colour type 4 or 6)."""
    with open(path, "rb") as f:
        header = f.read(26)
    return len(header) == 26 and header[25] in (4, 6)


def mixed_sizes(root: Path, sizes: dict[str, tuple[int, int]]) -> list[Problem]:
    """One problem when the scenes' image sizes (``name -> (width, height)``) differ."""
    by_size: dict[tuple[int, int], list[str]] = {}
    for name, size in sizes.items():
        by_size.setdefault(size, []).append(name)
    if len(by_size) < 2:
        return []
    parts = [f"{w}x{h} ({len(names)} scene(s), e.g. {names[0]})"
             for (w, h), names in sorted(by_size.items(), key=lambda kv: -len(kv[1]))]
    return [Problem(root, "scenes have mixed image sizes: " + ", ".join(parts)
                    + "; one dataset should hold one resolution")]


def check_dataset(root: Path, progress: bool = True) -> list[Problem]:
    """Every problem in a dataset; raises nothing for bad content, only collects."""
    try:
        dataset = Dataset.open(root)
    except DatasetError as e:
        return list(e.problems)
    problems: list[Problem] = []
    scenes: Iterable[Scene] = dataset.scenes
    if progress:
        scenes = tqdm(scenes, desc="check", unit="scene")
    sizes: dict[str, tuple[int, int]] = {}
    for scene in scenes:
        problems.extend(check_scene(scene))
        try:
            _, width, height = scene.camera
            sizes[scene.name] = (width, height)
        except DatasetError:
            pass  # reported by check_scene
    return problems + mixed_sizes(dataset.root, sizes)
