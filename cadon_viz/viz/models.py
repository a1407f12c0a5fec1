"""The models the app compares: loading runs, and analytic stand-ins with known answers.

Anything with ``describe(images) -> (B, D, H, W)`` (images ``uint8 (B, H, W,
3)``) serves, as :class:`cadon_viz.model.infer.DescriptorModel` does. The
stand-ins compute descriptors as a fixed function of each pixel, so the
right match of any click is known exactly; tests and the latency benchmark
use them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
import torch


class Describer(Protocol):
    """What the app needs of a model."""

    def describe(self, images: np.ndarray) -> torch.Tensor: ...


@dataclass(frozen=True, eq=False)
class NamedModel:
    """A model with the name shown in the app.

    Attributes:
        name: Short unique label (e.g. ``don`` or ``don-soft``).
        model: The describer.
        kernel: Heatmap kernel: ``exp(-d / kernel)``, in descriptor units.
        path: The checkpoint's stem (beside it lives the descriptor-colour projection,
            :mod:`cadon_viz.viz.projections`), None for in-memory models.
    """

    name: str
    model: Describer
    kernel: float = 0.25
    path: Path | None = None


class PositionModel:
    """Descriptor = normalised pixel position ``(u / W, v / H) * scale``.

    The best match of pixel ``(u, v)`` in any image of the same size is
    ``(u, v)`` itself, which makes click tests exact.
    """

    def __init__(self, scale: float = 1.0):
        self.scale = scale

    def describe(self, images: np.ndarray) -> torch.Tensor:
        images = np.asarray(images)
        images = images[None] if images.ndim == 3 else images
        b, h, w = images.shape[:3]
        v, u = torch.meshgrid(torch.arange(h, dtype=torch.float32),
                              torch.arange(w, dtype=torch.float32), indexing="ij")
        desc = torch.stack([u / w, v / h]) * self.scale
        return desc[None].expand(b, -1, -1, -1).contiguous()


class ColourModel:
    """Descriptor = RGB in ``[0, 1]``: matches the pixel of nearest colour.

    On :func:`cadon_viz.testing.spheres.write_sphere_scene` scenes, whose sphere is
    coloured by its world normal, this is the true correspondence.
    """

    def describe(self, images: np.ndarray) -> torch.Tensor:
        images = np.asarray(images)
        images = images[None] if images.ndim == 3 else images
        x = torch.from_numpy(np.array(images, copy=True)).float() / 255.0
        return x.permute(0, 3, 1, 2).contiguous()


def standin_models() -> list[NamedModel]:
    """The two known-answer stand-ins, named as the app shows them."""
    return [NamedModel("position", PositionModel(), kernel=0.05),
            NamedModel("colour", ColourModel(), kernel=0.1)]


def load_models(paths: list[Path], device: str | None = None,
                clutter_scale: float = 1.0) -> list[NamedModel]:
    """Loads run folders or checkpoints with the model stage's loader.

    Names come from the checkpoint's recorded variant, else the file or folder
    name, made unique with a suffix.

    Raises:
        FileNotFoundError / ValueError: from the checkpoint loader, naming the path.
    """
    from cadon_viz.model.checkpoint import resolve_model_path
    from cadon_viz.model.infer import DescriptorModel
    from cadon_viz.model.scale import AtScale, ByFrameKind, at_training_size

    out: list[NamedModel] = []
    seen: set[str] = set()
    for path in paths:
        model = DescriptorModel.load(Path(path), device=device)
        base = str(model.meta.get("variant") or Path(path).stem or "model")
        name, i = base, 2
        while name in seen:
            name, i = f"{base}-{i}", i + 1
        seen.add(name)
        describer = at_training_size(model)
        if clutter_scale != 1.0:  # clutter frames at another multiple of the training size
            describer = ByFrameKind(describer, AtScale(model, clutter_scale))
        out.append(NamedModel(name, describer,
                              kernel=float(model.meta.get("kernel", 0.25)),
                              path=resolve_model_path(Path(path))))
    return out
