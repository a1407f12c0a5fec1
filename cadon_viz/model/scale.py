"""Describing images at the size a model was trained at.

A model trained with ``--height``/``--width`` smaller or larger than the dataset's frames saw
its objects at that scale; describing full-size frames would show it objects at another. The
evaluations therefore describe each frame resized to the training size and bring the
descriptors back to the frame's pixels (bilinear), so that every model's best match is found
on the same pixel grid and its error measured the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import torch
import torch.nn.functional as F


def training_size(meta: dict[str, Any]) -> tuple[int, int] | None:
    """``(height, width)`` a checkpoint's JSON says it was trained at, or None (the frames' own)."""
    train = meta.get("train") or {}
    height, width = train.get("height"), train.get("width")
    if height is None or width is None:
        return None
    return int(height), int(width)


def resize_image(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """``(H, W[, C])`` -> ``(height, width[, C])`` by OpenCV's area interpolation: how training
    brings its frames to the training size (:func:`cadon_viz.train.frames.load_frame`) and how
    :class:`AtTrainingSize` brings a frame to it."""
    return cv2.resize(np.asarray(image), (width, height), interpolation=cv2.INTER_AREA)


def resize_images(images: np.ndarray, height: int, width: int) -> np.ndarray:
    """``uint8 (B, H, W, 3)`` -> ``uint8 (B, height, width, 3)`` (:func:`resize_image`)."""
    return np.stack([resize_image(image, height, width) for image in images])


def resize_descriptors(descriptors: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """``(B, D, h, w)`` -> ``float (B, D, height, width)`` by bilinear interpolation."""
    return F.interpolate(descriptors.float(), size=(height, width), mode="bilinear",
                         align_corners=False)


@dataclass(frozen=True)
class AtTrainingSize:
    """A describer that runs ``model`` at ``(height, width)`` and answers at the image's size.

    Attributes:
        model: Anything with ``describe(uint8 (B, H, W, 3)) -> (B, D, H, W)`` (a
            :class:`cadon_viz.model.infer.DescriptorModel`).
        height: Training height in pixels.
        width: Training width in pixels.
    """

    model: Any
    height: int
    width: int

    def describe(self, images: np.ndarray) -> torch.Tensor:
        images = images[None] if images.ndim == 3 else images
        h, w = images.shape[1:3]
        if (h, w) == (self.height, self.width):
            return self.model.describe(images)
        small = self.model.describe(resize_images(images, self.height, self.width))
        return resize_descriptors(small, h, w)


def at_training_size(model: Any) -> Any:
    """``model`` itself when it was trained at the frames' size, else it wrapped in
    :class:`AtTrainingSize`."""
    size = training_size(getattr(model, "meta", {}) or {})
    return model if size is None else AtTrainingSize(model, *size)


def scaled_size(size: tuple[int, int], factor: float, multiple: int = 8) -> tuple[int, int]:
    """``(height, width)`` times ``factor``, each rounded to a multiple of ``multiple`` (the
    network's stride), at least one multiple."""
    return tuple(max(multiple, int(round(s * factor / multiple)) * multiple)
                 for s in size)  # type: ignore[return-value]


@dataclass(frozen=True)
class AtScale:
    """A describer that runs ``model`` at ``factor`` times the size it was trained at (the
    image's own size for a model trained at the frames' size) and answers at the image's
    size: how a clutter frame, whose objects look about half as large as in the
    single-object captures (``scripts/object_scale.py``), is shown to the network with its
    objects at the size it learned them.

    Attributes:
        model: A :class:`cadon_viz.model.infer.DescriptorModel` (its ``meta`` gives the
            training size).
        factor: Multiple of the training size, > 0.
    """

    model: Any
    factor: float

    def __post_init__(self) -> None:
        if not self.factor > 0:
            raise ValueError(f"scale factor must be > 0, got {self.factor}")

    def describe(self, images: np.ndarray) -> torch.Tensor:
        images = images[None] if images.ndim == 3 else images
        base = training_size(getattr(self.model, "meta", {}) or {}) or images.shape[1:3]
        return AtTrainingSize(self.model, *scaled_size(base, self.factor)).describe(images)


@dataclass(frozen=True)
class ByFrameKind:
    """A describer with another describer for clutter (multi-object) frames.

    Attributes:
        frames: Describes every other frame (``describe``).
        clutter: Describes clutter frames (``describe_clutter``).
    """

    frames: Any
    clutter: Any

    def describe(self, images: np.ndarray) -> torch.Tensor:
        return self.frames.describe(images)

    def describe_clutter(self, images: np.ndarray) -> torch.Tensor:
        return self.clutter.describe(images)


def describe_as(describer: Any, images: np.ndarray, clutter: bool) -> torch.Tensor:
    """``describer``'s descriptors of ``images``, by ``describe_clutter`` for a clutter frame
    where it has one."""
    if clutter and hasattr(describer, "describe_clutter"):
        return describer.describe_clutter(images)
    return describer.describe(images)
