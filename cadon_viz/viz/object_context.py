"""The Match panel's object context search in clutter frames (:mod:`cadon_viz.model.context`).

A click's object context in a target depends on the source frame (its object's descriptors,
taken above the table of its depth) and the target, not on the clicked pixel: it is made on
the first click on a source and kept, so that later clicks on that source cost one distance
image per target. Only clutter (multi-object) targets get it; the others keep the plain
best match.
"""

from __future__ import annotations

import numpy as np
import torch

from cadon_viz.model.context import (
    ObjectContext,
    clicked_object,
    target_context,
)
from cadon_viz.viz.cache import LRU, DescriptorCache, FrameCache, FrameKey, above_table


class ContextImages:
    """Context images per (source frame, target frame, model), made from cached descriptors.

    Attributes:
        settings: The search's weight, window and sample.
    """

    def __init__(self, frames: FrameCache, descriptors: DescriptorCache,
                 settings: ObjectContext | None = None, capacity: int = 32):
        self.frames, self.descriptors = frames, descriptors
        self.settings = settings or ObjectContext()
        self._objects = LRU(capacity)  # (source, model) -> (N, D) object descriptors
        self._images = LRU(capacity)  # (source, target, model) -> (H, W) context image

    def is_clutter(self, key: FrameKey) -> bool:
        """Whether the frame belongs to a multi-object scene (where the search applies)."""
        return self.frames.dataset.scene(key[0]).meta.kind == "multi_object"

    def get(self, source: FrameKey, target: FrameKey, model: str) -> np.ndarray | None:
        """The target's context image for the object of the source frame, or None while a
        frame or its descriptors are not in memory yet (the click then searches plainly)."""
        source_desc = self.descriptors.peek(source, model)
        target_desc = self.descriptors.peek(target, model)
        record = self.frames.peek(source)
        if source_desc is None or target_desc is None or record is None:
            return None

        def objects() -> torch.Tensor:
            return clicked_object(source_desc, above_table(record), self.settings)

        def image() -> np.ndarray:
            found = self._objects.get_or_compute((source, model), objects)
            return target_context(target_desc, found, self.settings)

        return self._images.get_or_compute((source, target, model), image)
