"""Where each file of a Dense Object Nets scene lives.

A scene folder looks like this (``NNNNNN`` is the zero-padded frame index)::

    <scene>/scene.yaml                              our metadata (optional)
    <scene>/processed/images/NNNNNN_rgb.png         uint8 colour
    <scene>/processed/images/NNNNNN_depth.png       uint16 millimetres, 0 = no return
    <scene>/processed/images/pose_data.yaml         camera_to_world per index
    <scene>/processed/images/camera_info.yaml       ROS CameraInfo
    <scene>/processed/image_masks/NNNNNN_mask.png   0/1 object mask
    <scene>/processed/image_masks/NNNNNN_instance.png  uint16 instance ids (ours)
    <scene>/processed/ground_truth/NNNNNN_canonical.png  canonical coords (ours)
    <scene>/processed/ground_truth/keypoints.yaml   projected keypoints (ours)
    <scene>/processed/fusion_mesh.ply               TSDF mesh (ours)

This module names the paths only; the files' formats are in
:mod:`cadon_viz.data.scene_files`, atomic writes and YAML in :mod:`cadon_viz.data.files`.
"""

from __future__ import annotations

from pathlib import Path


def images_dir(scene_dir: Path) -> Path:
    return Path(scene_dir) / "processed" / "images"


def masks_dir(scene_dir: Path) -> Path:
    return Path(scene_dir) / "processed" / "image_masks"


def ground_truth_dir(scene_dir: Path) -> Path:
    return Path(scene_dir) / "processed" / "ground_truth"


def rgb_path(scene_dir: Path, index: int) -> Path:
    return images_dir(scene_dir) / f"{index:06d}_rgb.png"


def depth_path(scene_dir: Path, index: int) -> Path:
    return images_dir(scene_dir) / f"{index:06d}_depth.png"


def mask_path(scene_dir: Path, index: int) -> Path:
    return masks_dir(scene_dir) / f"{index:06d}_mask.png"


def instance_mask_path(scene_dir: Path, index: int) -> Path:
    return masks_dir(scene_dir) / f"{index:06d}_instance.png"


def canonical_path(scene_dir: Path, index: int) -> Path:
    return ground_truth_dir(scene_dir) / f"{index:06d}_canonical.png"


def pose_data_path(scene_dir: Path) -> Path:
    return images_dir(scene_dir) / "pose_data.yaml"


def camera_info_path(scene_dir: Path) -> Path:
    return images_dir(scene_dir) / "camera_info.yaml"


def scene_meta_path(scene_dir: Path) -> Path:
    return Path(scene_dir) / "scene.yaml"


def projected_keypoints_path(scene_dir: Path) -> Path:
    """The simulator's keypoints projected into every frame (ground truth of a generated
    scene); the hand-labelled benchmark format is :mod:`cadon_viz.data.keypoints`."""
    return ground_truth_dir(scene_dir) / "keypoints.yaml"


def default_mesh_path(scene_dir: Path) -> Path:
    return Path(scene_dir) / "processed" / "fusion_mesh.ply"
