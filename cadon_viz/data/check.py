"""``cadon-viz check``: walk a dataset and report every problem with its file."""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np
import yaml
from tqdm import tqdm

from cadon_viz.data import layout
from cadon_viz.data.errors import DatasetError, Problem
from cadon_viz.data.scene import Dataset, Scene
from cadon_viz.data.scene_files import (
    read_camera_info,
    read_depth,
    read_instance_mask,
    read_mask,
    read_pose_data,
    read_rgb,
)

_FRAME_FILE = re.compile(r"^(\d+)_(rgb|depth)\.png$")

# a scene's median depth below this (metres) is no sensor's: depth stored in another unit
MIN_PLAUSIBLE_DEPTH = 0.02
# ... or above this
MAX_PLAUSIBLE_DEPTH = 20.0
# the median depth may be at most this many times smaller than the cameras' spread
DEPTH_EXTENT_RATIO = 25.0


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
    camera = _try(problems, lambda: read_camera_info(layout.camera_info_path(d)))
    if camera is not None:
        problems.extend(camera_matrix_problems(layout.camera_info_path(d), *camera))
    poses = _try(problems, lambda: read_pose_data(layout.pose_data_path(d)))
    if not isinstance(poses, dict):
        return problems
    problems.extend(duplicate_frames(layout.pose_data_path(d)))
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
    medians: list[float] = []
    for index in poses:
        problems.extend(_check_frame(d, index, width, height, medians))
    problems.extend(depth_scale_problems(d, poses, medians))
    return problems


def camera_matrix_problems(path: Path, K: np.ndarray, width: int, height: int) -> list[Problem]:
    """What is wrong with the form of a camera matrix ``K`` read from ``path``.

    ``camera_matrix.data`` lists K row by row, ``[fx, s, cx, 0, fy, cy, 0, 0, 1]``; a
    converter that writes it column by column puts ``cx, cy`` in the last row.

    Args:
        path: The camera_info.yaml, for the messages.
        K: The 3x3 matrix as read (row-major).
        width: Image width in pixels.
        height: Image height in pixels.

    Returns:
        Empty when K is an upper-triangular pinhole matrix whose principal point lies in
        the image.
    """
    if K[0, 2] == 0 and K[1, 2] == 0 and (K[2, 0] != 0 or K[2, 1] != 0):
        return [Problem(path, f"camera_matrix looks stored column by column (its last row is "
                              f"{_row(K[2])}, the principal point sits there): data must "
                              f"list K row by row, [fx, 0, cx, 0, fy, cy, 0, 0, 1]")]
    problems = []
    if not np.allclose(K[2], [0.0, 0.0, 1.0]):
        problems.append(Problem(path, f"camera_matrix's last row is {_row(K[2])}, must be "
                                      f"[0, 0, 1] (K[2][2] = 1)"))
    if K[1, 0] != 0:
        problems.append(Problem(path, f"camera_matrix's K[1][0] is {K[1, 0]:g}, must be 0"))
    cx, cy = K[0, 2], K[1, 2]
    if not (0 <= cx <= width and 0 <= cy <= height):
        problems.append(Problem(path, f"camera_matrix's principal point ({cx:g}, {cy:g}) lies "
                                      f"outside the {width}x{height} image"))
    return problems


def _row(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"


def duplicate_frames(path: Path) -> list[Problem]:
    """One problem per frame index that ``pose_data.yaml`` lists more than once.

    A YAML reader keeps the last of duplicate keys without a word, so the earlier poses
    are lost; this reads the file's key nodes to find them.
    """
    try:
        root = yaml.compose(path.read_text(encoding="utf-8"), Loader=yaml.SafeLoader)
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return []  # reported when the file is read
    if not isinstance(root, yaml.MappingNode):
        return []
    lines: dict[int, list[int]] = {}
    for key, _ in root.value:
        try:
            index = int(key.value)
        except (TypeError, ValueError):
            continue  # reported when the file is read
        lines.setdefault(index, []).append(key.start_mark.line + 1)
    return [Problem(path, f"frame {index} is listed {len(at)} times (lines "
                          f"{', '.join(map(str, at))}); only the last pose would be read")
            for index, at in sorted(lines.items()) if len(at) > 1]


def depth_scale_problems(d: Path, poses: dict[int, np.ndarray],
                         medians: list[float]) -> list[Problem]:
    """A problem when a scene's depth is not in millimetres, judged by its scale.

    The median depth over the frames is compared with what a sensor returns (2 cm to
    20 m) and with the spread of the camera positions: a camera that moves over a metre
    around an object does not see it a few millimetres away (what metres stored as
    uint16 read as).

    Args:
        d: The scene folder.
        poses: Its frames' camera-to-world poses.
        medians: Each readable depth image's median over its valid pixels, in metres.
    """
    if not medians:
        return []
    depth = float(np.median(medians))
    centres = np.array([T[:3, 3] for T in poses.values()])
    spread = float(np.linalg.norm(centres - centres.mean(0), axis=1).max()) * 2
    where = layout.images_dir(d)
    unit = ("depth PNGs must hold uint16 millimetres (metres stored as uint16 read as 0 to "
            "a few mm)")
    if depth < MIN_PLAUSIBLE_DEPTH:
        return [Problem(where, f"depth images read as {depth * 1000:g} mm (median over "
                               f"{len(medians)} frame(s)), nearer than any depth sensor "
                               f"returns; {unit}")]
    if spread > 0 and depth * DEPTH_EXTENT_RATIO < spread:
        return [Problem(where, f"depth images read as {depth:.3g} m (median over "
                               f"{len(medians)} frame(s)) while the cameras move over "
                               f"{spread:.3g} m; {unit}")]
    if depth > MAX_PLAUSIBLE_DEPTH:
        return [Problem(where, f"depth images read as {depth:.3g} m (median over "
                               f"{len(medians)} frame(s)), farther than a depth sensor "
                               f"returns; {unit}, not a finer unit")]
    return []


def _check_frame(d: Path, index: int, width: int | None, height: int | None,
                 medians: list[float] | None = None) -> list[Problem]:
    """Every problem of one frame; appends its median valid depth to ``medians``."""
    problems: list[Problem] = []
    rgb_file, depth_file, mask_file = (
        layout.rgb_path(d, index),
        layout.depth_path(d, index),
        layout.mask_path(d, index),
    )
    for f in (rgb_file, depth_file, mask_file):
        if not f.is_file():
            problems.append(Problem(f, f"frame {index} is listed in pose_data.yaml but missing"))
    rgb = _try(problems, lambda: read_rgb(rgb_file)) if rgb_file.is_file() else None
    if rgb is not None and _has_alpha(rgb_file):
        problems.append(Problem(rgb_file, "colour image has an alpha channel (RGBA), which is "
                                          "ignored; save it as RGB"))
    depth = _try(problems, lambda: read_depth(depth_file)) if depth_file.is_file() else None
    mask = _try(problems, lambda: read_mask(mask_file)) if mask_file.is_file() else None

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
    elif isinstance(depth, np.ndarray) and medians is not None:
        medians.append(float(np.median(depth[depth > 0])))
    if isinstance(mask, np.ndarray) and not mask.any():
        problems.append(Problem(mask_file, "mask is empty (no object pixel)"))
    instance_file = layout.instance_mask_path(d, index)
    if instance_file.is_file():
        instance = _try(problems, lambda: read_instance_mask(instance_file))
        if isinstance(instance, np.ndarray) and isinstance(rgb, np.ndarray) and (
                instance.shape[:2] != rgb.shape[:2]):
            problems.append(Problem(instance_file, f"instance mask is {instance.shape[1]}x"
                                                   f"{instance.shape[0]} but rgb is "
                                                   f"{rgb.shape[1]}x{rgb.shape[0]}"))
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
