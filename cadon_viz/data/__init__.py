"""Datasets in the Dense Object Nets scene layout: read, write, check."""

from cadon_viz.data.errors import DatasetError, Problem
from cadon_viz.data.scene import Dataset, Frame, ObjectInfo, Scene, SceneMeta
from cadon_viz.data.writer import SceneWriter

__all__ = [
    "Dataset",
    "DatasetError",
    "Frame",
    "ObjectInfo",
    "Problem",
    "Scene",
    "SceneMeta",
    "SceneWriter",
]
