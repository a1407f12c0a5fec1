"""The settings of the object context search (:mod:`cadon_viz.model.context`), apart from
its tensor code so that command lines and evaluations can name them without loading torch."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ObjectContext:
    """Settings of the object context search.

    Attributes:
        weight: Weight of the context against the query's squared distance (0: the plain
            best match).
        radius: Half-width of the context's window as a fraction of the image diagonal (a
            window of ``2 r + 1`` pixels, ``r = radius * diagonal``, at least 1; 7 pixels
            at 320x240: the window that gains on both object sets of
            docs/results/clutter.md, where 0.0375 loses on one).
        samples: Object pixels sampled from the source image (seeded).
        seed: Seed of that sample.
    """

    weight: float = 4.0
    radius: float = 0.0175
    samples: int = 512
    seed: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.weight) and self.weight >= 0):
            raise ValueError(f"object context weight must be a number >= 0, got {self.weight}")
        if not (math.isfinite(self.radius) and 0 < self.radius <= 0.5):
            raise ValueError(f"object context radius must lie in (0, 0.5] of the image "
                             f"diagonal, got {self.radius}")
        if self.samples < 1:
            raise ValueError(f"object context samples must be >= 1, got {self.samples}")

    def radius_px(self, height: int, width: int) -> int:
        """The window's half-width in pixels for an image of ``height x width``."""
        return max(1, int(round(self.radius * math.hypot(height, width))))
