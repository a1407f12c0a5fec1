"""Colour maps of the app: matplotlib lookup tables, descriptor-distance heat colours and a
distinct colour per label."""

from __future__ import annotations

from functools import lru_cache

import numpy as np


@lru_cache(maxsize=8)
def colormap_lut(name: str = "inferno", n: int = 256) -> np.ndarray:
    """``(n, 3) uint8`` samples of a matplotlib colour map, low to high."""
    from matplotlib import colormaps

    values = colormaps[name](np.linspace(0.0, 1.0, n))[:, :3]
    lut = np.round(values * 255).astype(np.uint8)
    lut.setflags(write=False)
    return lut


@lru_cache(maxsize=32)
def kernel_lut(kernel: float, n: int = 1024, name: str = "inferno") -> tuple[np.ndarray, float]:
    """Lookup table from descriptor distance to the colour of ``exp(-d / kernel)``.

    Returns:
        ``(lut, d_max)``: entry ``i`` colours the distance ``i / (n - 1) * d_max``;
        distances beyond ``d_max`` (where the heat is below 1/1000) take the last entry.
    """
    if kernel <= 0:
        raise ValueError(f"kernel must be positive, got {kernel}")
    d_max = kernel * np.log(1000.0)
    d = np.linspace(0.0, d_max, n)
    heat = np.exp(-d / kernel)
    cmap = colormap_lut(name, 256)
    lut = cmap[np.clip(np.round(heat * 255), 0, 255).astype(np.intp)]
    lut.setflags(write=False)
    return lut, float(d_max)


def heat_colours(distance: np.ndarray, kernel: float) -> np.ndarray:
    """``uint8 (H, W, 3)`` colours of ``exp(-distance / kernel)`` through a lookup table."""
    lut, d_max = kernel_lut(float(kernel))
    n = lut.shape[0]
    idx = np.multiply(distance, (n - 1) / d_max, dtype=np.float32)
    np.clip(idx, 0, n - 1, out=idx)
    return lut.take(idx.astype(np.int32), axis=0)  # take: 5x faster than lut[idx] here


def label_colours(labels: list[str] | np.ndarray) -> tuple[np.ndarray, list[str]]:
    """A distinct ``uint8`` colour per distinct label; returns ``(colours (N, 3), names)``."""
    names = sorted({str(x) for x in labels})
    cmap = colormap_lut("tab10", 10) if len(names) <= 10 else colormap_lut("tab20", 20)
    table = {name: cmap[i % len(cmap)] for i, name in enumerate(names)}
    if not len(labels):
        return np.zeros((0, 3), np.uint8), names
    return np.stack([table[str(x)] for x in labels]).astype(np.uint8), names
