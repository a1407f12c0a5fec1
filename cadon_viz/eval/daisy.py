"""DAISY (scikit-image): the hand-crafted, non-semantic baseline descriptor.

It follows the same ``describe(images) -> (B, D, H, W)`` protocol as
:class:`cadon_viz.model.infer.DescriptorModel`, so evaluation treats it as one
more model. Images are padded by the descriptor radius (reflecting) so every
pixel, the border included, gets a descriptor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch


@dataclass(frozen=True)
class Daisy:
    """Dense DAISY descriptors.

    Attributes:
        radius_fraction: Outer radius as a fraction of the shorter image side.
        rings: Number of rings.
        histograms: Histograms per ring.
        orientations: Orientation bins per histogram.
    """

    radius_fraction: float = 0.06
    rings: int = 2
    histograms: int = 6
    orientations: int = 8
    name: str = "DAISY"

    @property
    def descriptor_dim(self) -> int:
        return (self.rings * self.histograms + 1) * self.orientations

    def describe_one(self, rgb: np.ndarray) -> np.ndarray:
        """``float32 (D, H, W)`` descriptors of one ``uint8 (H, W, 3)`` image."""
        from skimage.color import rgb2gray
        from skimage.feature import daisy

        gray = rgb2gray(np.asarray(rgb))
        radius = max(3, int(round(self.radius_fraction * min(gray.shape))))
        padded = np.pad(gray, radius, mode="reflect")
        desc = daisy(
            padded, step=1, radius=radius, rings=self.rings, histograms=self.histograms,
            orientations=self.orientations, normalization="l2",
        )
        return np.ascontiguousarray(desc.transpose(2, 0, 1), dtype=np.float32)

    def describe(self, images: np.ndarray) -> torch.Tensor:
        """``(B, D, H, W)`` descriptors of ``uint8 (B, H, W, 3)`` images."""
        images = np.asarray(images)
        if images.ndim == 3:
            images = images[None]
        return torch.from_numpy(np.stack([self.describe_one(im) for im in images]))
