"""Writing scenes in the Dense Object Nets layout, one committed frame at a time.

A frame's images are written first (each atomically); the frame is then
committed by rewriting ``pose_data.yaml`` atomically. A frame counts as
present only once it is listed there, so an interrupted writer leaves at
worst orphan image files that the next run overwrites.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cadon_viz.data import layout
from cadon_viz.data.files import (
    atomic_write_text,
    atomic_write_yaml,
    dump_yaml,
    load_yaml,
    read_yaml,
)
from cadon_viz.data.scene import Scene, SceneMeta
from cadon_viz.data.scene_files import (
    pose_entry_text,
    pose_entry_to_matrix,
    read_pose_data,
    write_camera_info,
    write_canonical,
    write_depth,
    write_instance_mask,
    write_mask,
    write_png,
)


class SceneWriter:
    """Writes (or resumes writing) one scene folder.

    Args:
        scene_dir: Folder to write; created if missing.
        K: 3x3 intrinsics of every frame.
        width: Image width.
        height: Image height.
        meta: Scene metadata written to ``scene.yaml``.
    """

    def __init__(
        self, scene_dir: Path, K: np.ndarray, width: int, height: int, meta: SceneMeta
    ):
        self.scene_dir = Path(scene_dir)
        self.width, self.height = int(width), int(height)
        layout.images_dir(self.scene_dir).mkdir(parents=True, exist_ok=True)
        layout.masks_dir(self.scene_dir).mkdir(parents=True, exist_ok=True)
        write_camera_info(layout.camera_info_path(self.scene_dir), K, width, height)
        self.write_meta(meta)
        pose_file = layout.pose_data_path(self.scene_dir)
        self.poses: dict[int, np.ndarray] = (
            read_pose_data(pose_file) if pose_file.is_file() else {}
        )
        # Committed entries keep the exact text they were written with (a resumed scene's
        # file is byte-identical to an uninterrupted one), and committing a frame costs one
        # serialised entry, not a re-dump of the whole file.
        self._entries: dict[int, str] = {}
        if self.poses:
            raw = read_yaml(pose_file)
            for key, value in raw.items():
                self._entries[int(key)] = dump_yaml({int(key): value})

    def write_meta(self, meta: SceneMeta) -> None:
        atomic_write_yaml(layout.scene_meta_path(self.scene_dir), meta.to_dict())

    @property
    def done(self) -> set[int]:
        """Indices already committed (skip these when resuming)."""
        return set(self.poses)

    def write_frame(
        self,
        index: int,
        rgb: np.ndarray,
        depth: np.ndarray,
        mask: np.ndarray,
        T_world_camera: np.ndarray,
        instance_mask: np.ndarray | None = None,
        canonical: np.ndarray | None = None,
    ) -> None:
        """Writes one frame's files, then commits it to ``pose_data.yaml``."""
        expected = (self.height, self.width)
        for name, image in (("rgb", rgb), ("depth", depth), ("mask", mask)):
            if image.shape[:2] != expected:
                raise ValueError(f"{name} is {image.shape[:2]}, expected {expected}")
        write_frame_files(self.scene_dir, index, rgb, depth, mask, instance_mask, canonical)
        self.commit(index, T_world_camera)

    def commit(self, index: int, T_world_camera: np.ndarray) -> None:
        """Lists frame ``index`` (whose files are written) in ``pose_data.yaml``."""
        T = np.asarray(T_world_camera, dtype=np.float64)
        self._entries[int(index)] = pose_entry_text(int(index), T)
        # read back through the same text, so in-memory poses equal what a reader gets
        self.poses[int(index)] = pose_entry_to_matrix(
            next(iter(load_yaml(self._entries[int(index)]).values()))
        )
        text = "".join(self._entries[i] for i in sorted(self._entries))
        atomic_write_text(layout.pose_data_path(self.scene_dir), text)

    def scene(self) -> Scene:
        return Scene(self.scene_dir)


def write_frame_files(
    scene_dir: Path,
    index: int,
    rgb: np.ndarray,
    depth: np.ndarray,
    mask: np.ndarray,
    instance_mask: np.ndarray | None = None,
    canonical: np.ndarray | None = None,
) -> None:
    """Writes one frame's image files (each atomically), without committing the frame."""
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError("rgb must be uint8 (H, W, 3)")
    d = Path(scene_dir)
    write_png(layout.rgb_path(d, index), rgb)
    write_depth(layout.depth_path(d, index), depth)
    write_mask(layout.mask_path(d, index), mask)
    if instance_mask is not None:
        write_instance_mask(layout.instance_mask_path(d, index), instance_mask)
    if canonical is not None:
        write_canonical(layout.canonical_path(d, index), canonical)
