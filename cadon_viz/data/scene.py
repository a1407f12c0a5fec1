"""Datasets, scenes and frames: a lazy, cached view of the scene layout.

Opening a dataset reads folder names only; a scene's yaml files are parsed on
first use, and images are decoded on request through a small bounded cache,
so a dataset of any size can be iterated without holding it in memory.

Example:
    >>> ds = Dataset.open("data/demo")                          # doctest: +SKIP
    >>> for scene in ds:                                        # doctest: +SKIP
    ...     for frame in scene.frames:
    ...         rgb, depth = frame.rgb(), frame.depth()
"""

from __future__ import annotations

import functools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np

from cadon_viz.data import layout, scene_files
from cadon_viz.data.errors import DatasetError
from cadon_viz.data.files import read_yaml
from cadon_viz.data.scene_files import read_camera_info, read_pose_data

SceneKind = Literal["single_object", "multi_object"]
Split = Literal["train", "test"]
SCHEMA_VERSION = 1


@dataclass(frozen=True)
class ObjectInfo:
    """One object instance present in a scene.

    Attributes:
        instance_id: Id in the scene's instance masks (1-based; 0 is background).
        object: Name of the instance class (e.g. ``can_03``); ``None`` if unknown.
        category: Category name (e.g. ``can``); ``None`` if unknown.
        distractor: True for clutter that belongs to no benchmark category.
    """

    instance_id: int
    object: str | None = None
    category: str | None = None
    distractor: bool = False


@dataclass(frozen=True)
class SceneMeta:
    """Contents of ``scene.yaml``, our additions to the Dense Object Nets layout.

    Attributes:
        kind: ``single_object`` sequence (training) or ``multi_object`` scene.
        objects: Instances in the scene, with labels when known.
        mesh: TSDF mesh path relative to the scene folder, once reconstructed.
        ground_truth: Free-form simulation ground truth (object poses, sizes,
            keypoint file), present only for generated data.
        split: ``train`` (default) or ``test``: test scenes (held-out instances, the
            evaluation's clutter scenes) are never used for training or for the similarity
            graph; where some ``multi_object`` scene is marked ``test``, one marked (or left)
            ``train`` is a multi-object training scene, never evaluated.
    """

    kind: SceneKind = "single_object"
    objects: tuple[ObjectInfo, ...] = ()
    mesh: str | None = None
    ground_truth: dict[str, Any] | None = None
    split: Split = "train"

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"schema_version": SCHEMA_VERSION, "kind": self.kind}
        if self.split != "train":
            out["split"] = self.split
        out["objects"] = [
            {k: v for k, v in vars(o).items() if v is not None and v is not False}
            for o in self.objects
        ]
        if self.mesh is not None:
            out["mesh"] = self.mesh
        if self.ground_truth is not None:
            out["ground_truth"] = self.ground_truth
        return out

    @staticmethod
    def from_dict(data: Any, path: Path) -> SceneMeta:
        if not isinstance(data, dict):
            raise DatasetError(path, "scene metadata must be a mapping")
        kind = data.get("kind", "single_object")
        if kind not in ("single_object", "multi_object"):
            raise DatasetError(path, f"kind must be single_object or multi_object, not {kind!r}")
        split = data.get("split", "train")
        if split not in ("train", "test"):
            raise DatasetError(path, f"split must be train or test, not {split!r}")
        objects = []
        for i, o in enumerate(data.get("objects") or []):
            if not isinstance(o, dict) or "instance_id" not in o:
                raise DatasetError(path, f"objects[{i}] needs an instance_id")
            try:
                objects.append(
                    ObjectInfo(
                        instance_id=int(o["instance_id"]),
                        object=o.get("object"),
                        category=o.get("category"),
                        distractor=bool(o.get("distractor", False)),
                    )
                )
            except (TypeError, ValueError):
                raise DatasetError(path, f"objects[{i}].instance_id is not an integer") from None
        return SceneMeta(
            kind=kind,
            objects=tuple(objects),
            mesh=data.get("mesh"),
            ground_truth=data.get("ground_truth"),
            split=split,
        )


# Decoded images are cached by (path, modification time), so a rewritten file is re-read.
@functools.lru_cache(maxsize=64)
def _cached(reader_name: str, path: str, mtime_ns: int) -> np.ndarray:
    array = getattr(scene_files, reader_name)(Path(path))
    array.setflags(write=False)
    return array


def _load(reader_name: str, path: Path) -> np.ndarray:
    try:
        mtime = path.stat().st_mtime_ns
    except FileNotFoundError:
        raise DatasetError(path, "file is missing") from None
    return _cached(reader_name, str(path), mtime)


@dataclass(frozen=True, eq=False)
class Frame:
    """One RGB-D frame with its camera. Images load on request and are read-only.

    Attributes:
        scene_dir: Folder of the scene the frame belongs to.
        index: Frame index as in ``pose_data.yaml`` (need not be contiguous).
        K: 3x3 intrinsics.
        T_world_camera: 4x4 camera-to-world pose.
        width: Image width in pixels.
        height: Image height in pixels.
    """

    scene_dir: Path
    index: int
    K: np.ndarray = field(repr=False)
    T_world_camera: np.ndarray = field(repr=False)
    width: int = 0
    height: int = 0

    @property
    def rgb_path(self) -> Path:
        return layout.rgb_path(self.scene_dir, self.index)

    @property
    def depth_path(self) -> Path:
        return layout.depth_path(self.scene_dir, self.index)

    @property
    def mask_path(self) -> Path:
        return layout.mask_path(self.scene_dir, self.index)

    @property
    def instance_mask_path(self) -> Path:
        return layout.instance_mask_path(self.scene_dir, self.index)

    @property
    def canonical_path(self) -> Path:
        return layout.canonical_path(self.scene_dir, self.index)

    def rgb(self) -> np.ndarray:
        """``uint8 (H, W, 3)`` RGB."""
        return self._checked("read_rgb", self.rgb_path)

    def depth(self) -> np.ndarray:
        """``float32 (H, W)`` depth in metres, 0 where the sensor saw nothing."""
        return self._checked("read_depth", self.depth_path)

    def mask(self) -> np.ndarray:
        """``bool (H, W)`` object mask (any object, for multi-object scenes)."""
        return self._checked("read_mask", self.mask_path)

    def instance_mask(self) -> np.ndarray:
        """``int32 (H, W)`` instance ids; falls back to the object mask (id 1)."""
        if self.instance_mask_path.is_file():
            return self._checked("read_instance_mask", self.instance_mask_path)
        return self.mask().astype(np.int32)

    def canonical(self) -> np.ndarray | None:
        """``float32 (H, W, 3)`` canonical object coordinates, or None without ground truth."""
        if not self.canonical_path.is_file():
            return None
        return self._checked("read_canonical", self.canonical_path)

    def _checked(self, reader: str, path: Path) -> np.ndarray:
        image = _load(reader, path)
        if image.shape[:2] != (self.height, self.width):
            raise DatasetError(
                path,
                f"image is {image.shape[1]}x{image.shape[0]} but camera_info.yaml says "
                f"{self.width}x{self.height}",
            )
        return image


@dataclass(frozen=True, eq=False)
class Scene:
    """One scene folder: a single-object training sequence or a multi-object scene."""

    path: Path

    @property
    def name(self) -> str:
        return self.path.name

    @functools.cached_property
    def meta(self) -> SceneMeta:
        meta_file = layout.scene_meta_path(self.path)
        if not meta_file.is_file():
            return SceneMeta()
        return SceneMeta.from_dict(read_yaml(meta_file), meta_file)

    @functools.cached_property
    def camera(self) -> tuple[np.ndarray, int, int]:
        """``(K, width, height)`` from camera_info.yaml."""
        return read_camera_info(layout.camera_info_path(self.path))

    @functools.cached_property
    def poses(self) -> dict[int, np.ndarray]:
        return read_pose_data(layout.pose_data_path(self.path))

    @functools.cached_property
    def frames(self) -> tuple[Frame, ...]:
        K, width, height = self.camera
        return tuple(
            Frame(self.path, i, K, T, width, height) for i, T in self.poses.items()
        )

    @property
    def indices(self) -> list[int]:
        return list(self.poses)

    def frame(self, index: int) -> Frame:
        for f in self.frames:
            if f.index == index:
                return f
        raise KeyError(f"{self.path}: no frame {index} (have {self.indices[:5]}...)")

    @property
    def mesh_path(self) -> Path | None:
        """The TSDF mesh if one exists (the one named in scene.yaml, else the default)."""
        named = self.path / self.meta.mesh if self.meta.mesh else None
        for candidate in (named, layout.default_mesh_path(self.path)):
            if candidate is not None and candidate.is_file():
                return candidate
        return None

    def __len__(self) -> int:
        return len(self.poses)


def is_scene_dir(path: Path) -> bool:
    images = layout.images_dir(path)
    return (images / "pose_data.yaml").exists() or (images / "camera_info.yaml").exists()


@dataclass(frozen=True, eq=False)
class Dataset:
    """A folder of scene folders in the Dense Object Nets layout."""

    root: Path
    scenes: tuple[Scene, ...]

    @staticmethod
    def open(root: Path | str) -> Dataset:
        """Opens a dataset folder (reads folder names only).

        Raises:
            DatasetError: if the folder does not exist or holds no scene.
        """
        root = Path(root)
        if not root.is_dir():
            raise DatasetError(root, "dataset folder does not exist")
        if is_scene_dir(root):  # a single scene given directly
            return Dataset(root.parent, (Scene(root),))
        scenes = tuple(Scene(p) for p in sorted(root.iterdir()) if p.is_dir() and is_scene_dir(p))
        if not scenes:
            raise DatasetError(
                root, "no scenes found (expected <scene>/processed/images/pose_data.yaml)"
            )
        return Dataset(root, scenes)

    def scene(self, name: str) -> Scene:
        for s in self.scenes:
            if s.name == name:
                return s
        raise KeyError(f"{self.root}: no scene named {name!r}")

    def by_kind(self, kind: SceneKind) -> list[Scene]:
        return [s for s in self.scenes if s.meta.kind == kind]

    def training_sequences(self) -> list[Scene]:
        """Single-object sequences of the training split (what training and the graph use)."""
        return [s for s in self.scenes
                if s.meta.kind == "single_object" and s.meta.split == "train" and len(s) > 0]

    def _clutter_split(self) -> bool:
        """Whether any multi-object scene is marked ``split: test`` (then the unmarked or
        ``train`` ones are training scenes; otherwise every one is an evaluation scene, as in
        a dataset whose held-out sequences alone carry the split)."""
        return any(s.meta.split == "test" for s in self.by_kind("multi_object"))

    def evaluation_clutter(self) -> list[Scene]:
        """Multi-object scenes the evaluation uses (``cadon-viz benchmark``, ``eval
        landing``): those marked ``split: test``, or every one where none is marked."""
        multi = self.by_kind("multi_object")
        return [s for s in multi if s.meta.split == "test"] if self._clutter_split() else multi

    def training_clutter(self) -> list[Scene]:
        """Multi-object scenes of the training split with a frame (within-scene pairs,
        ``--clutter.multi-object``); none where no multi-object scene is marked
        ``split: test``, since those are all evaluation scenes."""
        if not self._clutter_split():
            return []
        return [s for s in self.by_kind("multi_object") if s.meta.split == "train" and len(s) > 0]

    def __iter__(self) -> Iterator[Scene]:
        return iter(self.scenes)

    def __len__(self) -> int:
        return len(self.scenes)


_T = TypeVar("_T")


def evenly_spaced(items: Sequence[_T], most: int | None) -> list[_T]:
    """At most ``most`` of ``items``, evenly spaced from the first to the last (all of them
    when ``most`` is None or not smaller than their number)."""
    if most is None or len(items) <= most:
        return list(items)
    keep = np.unique(np.linspace(0, len(items) - 1, most).round().astype(int))
    return [items[i] for i in keep]
