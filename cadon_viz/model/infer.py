"""Inference: a descriptor network loaded from a checkpoint and checked against it.

``describe`` runs in fp16 with channels_last on a GPU and fp32 on the CPU. What a click
computes on the descriptors it returns (best match, heatmap, 3D point) lives in
:mod:`cadon_viz.model.query`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from cadon_viz.model.checkpoint import (
    CheckpointError,
    load_checkpoint,
    resolve_model_path,
    shape_mismatch,
)
from cadon_viz.model.network import DenseObjectNet, NetworkConfig


def network_config_from_dict(data: dict[str, Any]) -> NetworkConfig:
    """A :class:`NetworkConfig` for rebuilding a saved network (no ImageNet loading)."""
    return NetworkConfig(
        backbone=data.get("backbone", "resnet34"),
        descriptor_dim=int(data.get("descriptor_dim", 5)),
        imagenet=False,
        weights_path=None,
        norm=data.get("norm", "batch"),
        decoder=data.get("decoder", "dilated"),
    )


def _network_for(meta: dict[str, Any], stem: Path) -> DenseObjectNet:
    """The untrained network a checkpoint record describes (CheckpointError if none)."""
    record = meta.get("network", {})
    try:
        if not isinstance(record, dict):
            raise TypeError("'network' must be a mapping")
        return DenseObjectNet(network_config_from_dict(record))
    except (TypeError, ValueError) as e:
        raise CheckpointError(f"{stem}.json: bad network description ({e})") from None


@dataclass(frozen=True, eq=False)
class DescriptorModel:
    """A descriptor network ready for inference.

    Attributes:
        network: The network, in eval mode, on ``device``.
        config: Its shape.
        device: Where it runs.
        meta: The checkpoint's JSON record (variant, data, step, metrics).
    """

    network: DenseObjectNet
    config: NetworkConfig
    device: torch.device
    meta: dict[str, Any]

    @property
    def descriptor_dim(self) -> int:
        return self.config.descriptor_dim

    @property
    def dtype(self) -> torch.dtype:
        return torch.float16 if self.device.type == "cuda" else torch.float32

    @staticmethod
    def load(path: Path | str, device: str | torch.device | None = None) -> DescriptorModel:
        """Loads a checkpoint (file, stem or run folder) for inference.

        Raises:
            CheckpointError: naming the file when it is missing, unreadable, holds
                non-finite weights, or its weights do not fit the network its JSON describes.
        """
        device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
        stem = resolve_model_path(Path(path))
        weights, meta, _ = load_checkpoint(stem)
        network = _network_for(meta, stem)
        problems = shape_mismatch(weights, network.state_dict())
        if problems:
            more = f" (and {len(problems) - 3} more)" if len(problems) > 3 else ""
            raise CheckpointError(
                f"{stem}.safetensors: weights do not fit the {network.config.backbone} network "
                f"with D={network.config.descriptor_dim} that {stem.name}.json describes: "
                + "; ".join(problems[:3]) + more)
        network.load_state_dict(weights)
        return DescriptorModel.wrap(network, device, meta)

    @staticmethod
    def wrap(
        network: DenseObjectNet, device: str | torch.device, meta: dict | None = None
    ) -> DescriptorModel:
        """Prepares an in-memory network for inference (moves it; fp16 on GPU)."""
        device = torch.device(device)
        network = network.to(device).eval()
        if device.type == "cuda":
            network = network.half().to(memory_format=torch.channels_last)
        return DescriptorModel(network, network.config, device, dict(meta or {}))

    @torch.inference_mode()
    def describe(self, images: torch.Tensor | np.ndarray) -> torch.Tensor:
        """Dense descriptors of a batch of images.

        Args:
            images: ``uint8 (B, H, W, 3)`` (numpy or torch) or ``float (B, 3, H, W)``
                in [0, 1]; a single image without the batch axis is accepted.

        Returns:
            ``(B, D, H, W)`` descriptors on ``device`` (fp16 on GPU, fp32 on CPU).
        """
        if isinstance(images, np.ndarray) and not images.flags.writeable:
            images = np.array(images)  # dataset frames are read-only; torch wants to own them
        x = torch.as_tensor(images)
        if x.dtype == torch.uint8:
            x = x[None] if x.ndim == 3 else x
            x = x.permute(0, 3, 1, 2)
            x = x.to(self.device, non_blocking=True).to(self.dtype) / 255.0
        else:
            x = x[None] if x.ndim == 3 else x
            x = x.to(self.device, dtype=self.dtype)
        if x.ndim != 4 or x.shape[1] != 3:
            raise ValueError(f"images must be (B, H, W, 3) uint8 or (B, 3, H, W) float, "
                             f"got {tuple(images.shape)}")
        if self.device.type == "cuda":
            x = x.contiguous(memory_format=torch.channels_last)
        return self.network(x)
