"""Datasets in the Dense Object Nets scene layout: read, write, check; the keypoint benchmark's
file format; the table-plane foreground of a depth image.

Where each file of a scene lives is :mod:`cadon_viz.data.layout`; the files' formats are
:mod:`cadon_viz.data.scene_files`, atomic writes and YAML :mod:`cadon_viz.data.files`.
"""

from cadon_viz.data.errors import DatasetError as DatasetError
from cadon_viz.data.errors import Problem as Problem
from cadon_viz.data.foreground import foreground_mask as foreground_mask
from cadon_viz.data.keypoints import KeypointFile as KeypointFile
from cadon_viz.data.keypoints import load_keypoints as load_keypoints
from cadon_viz.data.keypoints import save_keypoints as save_keypoints
from cadon_viz.data.scene import Dataset as Dataset
from cadon_viz.data.scene import Frame as Frame
from cadon_viz.data.scene import ObjectInfo as ObjectInfo
from cadon_viz.data.scene import Scene as Scene
from cadon_viz.data.scene import SceneMeta as SceneMeta
from cadon_viz.data.writer import SceneWriter as SceneWriter

__all__ = [
    "Dataset",
    "DatasetError",
    "Frame",
    "KeypointFile",
    "ObjectInfo",
    "Problem",
    "Scene",
    "SceneMeta",
    "SceneWriter",
    "foreground_mask",
    "load_keypoints",
    "save_keypoints",
]
