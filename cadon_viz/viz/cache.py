"""The app's shared caches: decoded frames and descriptor images, each under its own lock.

A frame is read from disk once when first selected; descriptor images, and
their colours (:mod:`cadon_viz.viz.descriptor_colours`), are computed once per
(frame, model). Clicks only read these caches.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import torch

from cadon_viz.data.scene import Dataset
from cadon_viz.model.scale import describe_as
from cadon_viz.viz.descriptor_colours import apply_projection
from cadon_viz.viz.models import NamedModel
from cadon_viz.viz.projections import ProjectionStore

FrameKey = tuple[str, int]  # (scene name, frame index)


@dataclass(frozen=True, eq=False)
class FrameRecord:
    """One decoded frame held in memory.

    Attributes:
        key: ``(scene name, frame index)``.
        rgb: ``uint8 (H, W, 3)``.
        depth: ``float32 (H, W)`` metres.
        mask: ``bool (H, W)`` object mask.
        K: 3x3 intrinsics.
        T_world_camera: 4x4 pose.
    """

    key: FrameKey
    rgb: np.ndarray
    depth: np.ndarray
    mask: np.ndarray
    K: np.ndarray
    T_world_camera: np.ndarray

    @property
    def label(self) -> str:
        return frame_label(self.key)


def frame_label(key: FrameKey) -> str:
    return f"{key[0]} / {key[1]:06d}"


class LRU:
    """A small thread-safe LRU map that computes missing values once."""

    def __init__(self, capacity: int):
        self.capacity = capacity
        self._items: OrderedDict = OrderedDict()
        self._lock = threading.Lock()
        self._compute_lock = threading.Lock()

    def peek(self, key):
        with self._lock:
            value = self._items.get(key)
            if value is not None:
                self._items.move_to_end(key)
            return value

    def get_or_compute(self, key, compute):
        value = self.peek(key)
        if value is not None:
            return value
        with self._compute_lock:  # one computation at a time; re-check after waiting
            value = self.peek(key)
            if value is None:
                value = compute()
                with self._lock:
                    self._items[key] = value
                    while len(self._items) > self.capacity:
                        self._items.popitem(last=False)
        return value

    def __len__(self) -> int:
        with self._lock:
            return len(self._items)


class FrameCache:
    """Decoded frames of a dataset, read on first use."""

    def __init__(self, dataset: Dataset, capacity: int = 256):
        self.dataset = dataset
        self._lru = LRU(capacity)

    def get(self, key: FrameKey) -> FrameRecord:
        def load() -> FrameRecord:
            frame = self.dataset.scene(key[0]).frame(key[1])
            return FrameRecord(key, np.asarray(frame.rgb()), np.asarray(frame.depth()),
                               np.asarray(frame.mask()), np.asarray(frame.K),
                               np.asarray(frame.T_world_camera))

        return self._lru.get_or_compute(key, load)

    def peek(self, key: FrameKey) -> FrameRecord | None:
        return self._lru.peek(key)


class DescriptorCache:
    """``(D, H, W)`` float32 CPU descriptor images per (frame, model name), each with a
    half-resolution copy for drawing heatmaps, and their descriptor colours.

    ``get`` runs the network on a miss; ``peek`` never does (the click path
    uses only ``peek``, ``peek_small`` and ``peek_colours``). Each model's colour
    projection is in :attr:`projections`.
    """

    def __init__(self, frames: FrameCache, models: list[NamedModel], capacity: int = 96,
                 index_capacity: int = 16):
        self.frames = frames
        self.models = {m.name: m for m in models}
        self._lru = LRU(capacity)
        self._indices = LRU(index_capacity)  # about 8 (D + 1) bytes a pixel each
        self._above_table = LRU(index_capacity)  # the same over the pixels above the table
        self._table_masks = LRU(index_capacity)  # per frame, shared by every model
        self._colours = LRU(capacity)
        self._mesh_colours = LRU(16)
        self.projections = ProjectionStore(frames.dataset, models)
        self.computed = 0  # network runs so far, for tests

    def get(self, key: FrameKey, model: str) -> torch.Tensor:
        def compute() -> tuple[torch.Tensor, torch.Tensor]:
            rgb = self.frames.get(key).rgb
            clutter = self.frames.dataset.scene(key[0]).meta.kind == "multi_object"
            out = describe_as(self.models[model].model, rgb[None], clutter)[0]
            self.computed += 1
            full = out.detach().to("cpu", torch.float32).contiguous()
            return full, full[:, ::2, ::2].contiguous()

        return self._lru.get_or_compute((key, model), compute)[0]

    def peek(self, key: FrameKey, model: str) -> torch.Tensor | None:
        value = self._lru.peek((key, model))
        return None if value is None else value[0]

    def peek_small(self, key: FrameKey, model: str) -> torch.Tensor | None:
        """Every second row and column of the descriptors (for the heatmap picture)."""
        value = self._lru.peek((key, model))
        return None if value is None else value[1]

    def peek_index(self, key: FrameKey, model: str):
        """The nearest-neighbour index of the descriptors (see :meth:`warm`), or None."""
        return self._indices.peek((key, model))

    def peek_above_table_index(self, key: FrameKey, model: str) -> RegionIndex | None:
        """The index over the pixels standing above the table in the frame's depth
        (:func:`cadon_viz.data.foreground.foreground_mask`; see :meth:`warm`), or None."""
        return self._above_table.peek((key, model))

    def colours(self, key: FrameKey, model: str) -> np.ndarray:
        """``uint8 (H, W, 3)`` descriptor colours of a frame (computes what is missing:
        descriptors, the model's projection)."""
        def compute() -> np.ndarray:
            return apply_projection(self.projections.get(model), self.get(key, model))

        return self._colours.get_or_compute((key, model), compute)

    def peek_colours(self, key: FrameKey, model: str) -> np.ndarray | None:
        """The frame's descriptor colours if they are computed (never computes)."""
        return self._colours.peek((key, model))

    def mesh_colours(self, scene: str, model: str, vertices: np.ndarray,
                     most_frames: int = 30) -> np.ndarray:
        """``float (V, 3)`` descriptor colours of a scene's mesh vertices, averaged over
        up to ``most_frames`` of its frames that see each vertex (kept per mesh)."""
        from cadon_viz.data.scene import evenly_spaced
        from cadon_viz.recon.vertex_colours import View, fuse_vertex_colours

        def compute() -> np.ndarray:
            frames = evenly_spaced(self.frames.dataset.scene(scene).frames, most_frames)
            views = []
            for frame in frames:
                rec = self.frames.get((scene, frame.index))
                views.append(View(self.colours(rec.key, model), rec.depth, rec.K,
                                  rec.T_world_camera))
            return fuse_vertex_colours(vertices, views)[0]

        return self._mesh_colours.get_or_compute((scene, model, len(vertices)), compute)

    def warm(self, keys: list[FrameKey]) -> None:
        """Computes every model's descriptors for these frames, their colours and a
        nearest-neighbour index over their pixels (selection time, not click)."""
        for key in keys:
            for name in self.models:
                desc = self.get(key, name)
                self._indices.get_or_compute((key, name), lambda d=desc: pixel_index(d))
                region = self._table_masks.get_or_compute(key, lambda k=key: above_table(
                    self.frames.get(k)))
                self._above_table.get_or_compute(
                    (key, name), lambda d=desc, r=region: region_index(d, r))
                try:
                    self.colours(key, name)
                except Exception as e:  # noqa: BLE001 - matching works without colours
                    self.projections.errors[name] = f"{type(e).__name__}: {e}"


@dataclass(frozen=True)
class RegionIndex:
    """A k-d tree over some pixels of a descriptor image, and the flat pixel of each point.

    Attributes:
        tree: ``scipy.spatial.cKDTree`` over the region's descriptors (None: empty region).
        flat: ``(N,)`` flat index ``v * W + u`` of each point.
        width: Image width.
    """

    tree: object | None
    flat: np.ndarray
    width: int


def above_table(frame: FrameRecord) -> np.ndarray:
    """``bool (H, W)``: the frame's pixels more than 1 cm above the table plane of its depth
    (no labels; :mod:`cadon_viz.data.foreground`)."""
    from cadon_viz.data.foreground import foreground_mask

    return foreground_mask(frame.depth, frame.K)


def above_table_index(descriptors: torch.Tensor, frame: FrameRecord) -> RegionIndex:
    """A :class:`RegionIndex` over the pixels above the table (:func:`above_table`)."""
    return region_index(descriptors, above_table(frame))


def region_index(descriptors: torch.Tensor, region: np.ndarray) -> RegionIndex:
    """A :class:`RegionIndex` over the pixels of ``bool (H, W)`` ``region`` (none if its size
    is not the descriptors')."""
    from scipy.spatial import cKDTree

    d, height, width = descriptors.shape
    if region.shape != (height, width):
        region = np.zeros((height, width), dtype=bool)
    flat = np.flatnonzero(region)
    points = descriptors.detach().to("cpu", torch.float32).reshape(d, -1).T.numpy()[flat]
    tree = cKDTree(points, balanced_tree=False, compact_nodes=False) if flat.size else None
    return RegionIndex(tree, flat, width)


def pixel_index(descriptors: torch.Tensor):
    """A k-d tree over the pixels of a ``(D, H, W)`` descriptor image.

    An exact nearest-neighbour query takes tens of microseconds where a scan of every
    pixel takes a millisecond or more (:func:`cadon_viz.viz.matching.nearest_pixel`).
    """
    from scipy.spatial import cKDTree

    d = descriptors.shape[0]
    points = descriptors.detach().to("cpu", torch.float32).reshape(d, -1).T.numpy()
    return cKDTree(points, balanced_tree=False, compact_nodes=False)
