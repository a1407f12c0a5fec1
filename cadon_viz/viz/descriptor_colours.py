"""Descriptor images as colour: one fixed projection of D channels to RGB per model.

The projection is fitted once, on sampled object and background pixels, and kept
(see :mod:`cadon_viz.viz.projections` for where), so that the same descriptor gets
the same colour in every frame, scene and restart. With D > 3 it is the three
principal components of the sample; with D <= 3 the channels themselves (padded
with a constant grey channel when D < 3). Each output channel is stretched over
a robust range of the sample: its 1st to 99th percentile.

Example:
    >>> proj = fit_projection(samples)            # doctest: +SKIP
    >>> rgb = apply_projection(proj, descriptors)  # (H, W, 3) uint8  # doctest: +SKIP
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

FORMAT = "cadon-viz-projection"
VERSION = 1
PERCENTILES = (1.0, 99.0)
BACKGROUND_GREY = 48  # masked-out pixels in the object-only view


@dataclass(frozen=True, eq=False)
class Projection:
    """A fixed map from D-dimensional descriptors to RGB.

    Attributes:
        mean: ``(D,)`` subtracted before projecting.
        components: ``(3, D)`` rows: the output channels.
        low: ``(3,)`` projected value shown as 0 (the low percentile).
        high: ``(3,)`` projected value shown as 255 (the high percentile).
        info: What it was fitted on (dataset, frames, pixels, checkpoint hash).
    """

    mean: np.ndarray
    components: np.ndarray
    low: np.ndarray
    high: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def dim(self) -> int:
        return int(self.components.shape[1])


def _orient(components: np.ndarray) -> np.ndarray:
    """Each row with its largest-magnitude entry made positive (PCA's sign is arbitrary)."""
    rows = np.asarray(components, np.float64).copy()
    for row in rows:
        if row[np.argmax(np.abs(row))] < 0:
            row *= -1.0
    return rows


def _components(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(mean, (3, D) components)`` of ``(N, D)`` samples: PCA, or the channels if D <= 3."""
    dim = samples.shape[1]
    if dim <= 3:
        return np.zeros(dim), np.eye(3, dim)  # rows beyond D are zero: constant channels
    mean = samples.mean(axis=0)
    _, _, vt = np.linalg.svd(samples - mean, full_matrices=False)
    return mean, _orient(vt[:3])


def robust_range(values: np.ndarray, percentiles: tuple[float, float] = PERCENTILES
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Per-column ``(low, high)`` percentiles of ``(N, C)`` values, never an empty range.

    A column whose percentiles coincide (e.g. a constant channel) gets ``low - 1`` to
    ``high + 1``, so it shows as mid grey instead of dividing by zero.
    """
    values = np.asarray(values, np.float64)
    low = np.percentile(values, percentiles[0], axis=0)
    high = np.percentile(values, percentiles[1], axis=0)
    flat = high - low < 1e-9
    return np.where(flat, low - 1.0, low), np.where(flat, high + 1.0, high)


def fit_projection(samples: np.ndarray, info: dict[str, Any] | None = None) -> Projection:
    """Fits the projection to ``(N, D)`` descriptor samples (object and background pixels).

    Raises:
        ValueError: if there are no samples or they are not finite.
    """
    x = np.asarray(samples, np.float64)
    if x.ndim != 2 or x.shape[0] < 2:
        raise ValueError(f"need (N >= 2, D) samples to fit a projection, got {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError("descriptor samples are not all finite")
    mean, comps = _components(x)
    low, high = robust_range((x - mean) @ comps.T)
    return Projection(mean, comps, low, high, dict(info or {}))


def project(proj: Projection, descriptors: torch.Tensor | np.ndarray) -> np.ndarray:
    """``float32 (H, W, 3)`` in [0, 1]: a ``(D, H, W)`` descriptor image projected.

    Raises:
        ValueError: if D is not the projection's.
    """
    d = torch.as_tensor(descriptors).detach().to("cpu", torch.float32)
    if d.ndim != 3 or d.shape[0] != proj.dim:
        raise ValueError(f"expected ({proj.dim}, H, W) descriptors, got {tuple(d.shape)}")
    dim, h, w = d.shape
    x = d.reshape(dim, -1).T.numpy() - proj.mean.astype(np.float32)
    y = x @ proj.components.T.astype(np.float32)
    scale = (proj.high - proj.low).astype(np.float32)
    y = np.clip((y - proj.low.astype(np.float32)) / scale, 0.0, 1.0)
    return y.reshape(h, w, 3)


def apply_projection(proj: Projection, descriptors: torch.Tensor | np.ndarray,
                     mask: np.ndarray | None = None) -> np.ndarray:
    """``uint8 (H, W, 3)`` descriptor colours; outside ``mask`` (if given) a dark grey."""
    rgb = np.round(project(proj, descriptors) * 255.0).astype(np.uint8)
    if mask is not None:
        rgb[~np.asarray(mask, bool)] = BACKGROUND_GREY
    return rgb


def sample_pixels(descriptors: torch.Tensor | np.ndarray, mask: np.ndarray, per_side: int,
                  rng: np.random.Generator) -> np.ndarray:
    """``(N, D)`` descriptors of up to ``per_side`` object and ``per_side`` background
    pixels of one ``(D, H, W)`` image, drawn without replacement."""
    d = torch.as_tensor(descriptors).detach().to("cpu", torch.float32)
    flat = d.reshape(d.shape[0], -1).T.numpy()
    m = np.asarray(mask, bool).reshape(-1)
    picks = []
    for where in (np.flatnonzero(m), np.flatnonzero(~m)):
        if len(where):
            picks.append(rng.choice(where, min(per_side, len(where)), replace=False))
    return flat[np.concatenate(picks)] if picks else flat[:0]


# --------------------------------------------------------------------------- storage


def to_dict(proj: Projection) -> dict[str, Any]:
    return {"format": FORMAT, "version": VERSION, "dim": proj.dim,
            "mean": proj.mean.tolist(), "components": proj.components.tolist(),
            "low": proj.low.tolist(), "high": proj.high.tolist(),
            "percentiles": list(PERCENTILES), "info": proj.info}


def from_dict(data: dict[str, Any]) -> Projection:
    """The projection a :func:`to_dict` record describes.

    Raises:
        ValueError: if the record is not a projection or its shapes disagree.
    """
    if data.get("format") != FORMAT or data.get("version") != VERSION:
        raise ValueError(f"not a {FORMAT} v{VERSION} record")
    mean = np.asarray(data["mean"], np.float64)
    comps = np.asarray(data["components"], np.float64)
    low, high = (np.asarray(data[k], np.float64) for k in ("low", "high"))
    dim = int(data["dim"])
    if mean.shape != (dim,) or comps.shape != (3, dim) or low.shape != (3,) \
            or high.shape != (3,) or not (high > low).all():
        raise ValueError("projection record has inconsistent shapes or an empty range")
    return Projection(mean, comps, low, high, dict(data.get("info") or {}))


def save_projection(path: Path, proj: Projection) -> None:
    """Writes the projection as JSON through a temporary file and a rename (atomic)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(to_dict(proj), f, indent=1)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_projection(path: Path) -> Projection:
    """Reads a projection written by :func:`save_projection`.

    Raises:
        OSError: if the file cannot be read.
        ValueError: if it is not a valid projection record.
    """
    try:
        data = json.loads(Path(path).read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not JSON ({e})") from None
    return from_dict(data)
