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
from cadon_viz.data.scene import Scene, SceneMeta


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
        layout.write_camera_info(layout.camera_info_path(self.scene_dir), K, width, height)
        self.write_meta(meta)
        pose_file = layout.pose_data_path(self.scene_dir)
        self.poses: dict[int, np.ndarray] = (
            layout.read_pose_data(pose_file) if pose_file.is_file() else {}
        )

    def write_meta(self, meta: SceneMeta) -> None:
        layout.atomic_write_yaml(layout.scene_meta_path(self.scene_dir), meta.to_dict())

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
        if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
            raise ValueError("rgb must be uint8 (H, W, 3)")
        d = self.scene_dir
        layout.write_png(layout.rgb_path(d, index), rgb)
        layout.write_depth(layout.depth_path(d, index), depth)
        layout.write_mask(layout.mask_path(d, index), mask)
        if instance_mask is not None:
            layout.write_instance_mask(layout.instance_mask_path(d, index), instance_mask)
        if canonical is not None:
            layout.write_canonical(layout.canonical_path(d, index), canonical)
        self.poses[int(index)] = np.asarray(T_world_camera, dtype=np.float64)
        layout.write_pose_data(layout.pose_data_path(d), self.poses)

    def scene(self) -> Scene:
        return Scene(self.scene_dir)
