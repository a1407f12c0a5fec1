"""Inference: a loaded descriptor network, and the pure tensor functions a click
in the browser runs on cached descriptors (best match, heatmap, 3D point).

``describe`` runs in fp16 with channels_last on a GPU and fp32 on the CPU. The
per-click functions never touch the network or the disk.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from cadon_viz.geometry import backproject, transform_points, valid_depth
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


# --------------------------------------------------------------------------- per-click maths


def squared_distance_image(query: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """``(H, W)`` squared distance from a ``(D,)`` query to every pixel of ``(D, H, W)``.

    Accumulates one channel at a time in place: no ``(D, H, W)`` temporary. On the CPU
    the loop runs in numpy, about 2.5x faster than the same torch ops for one query.
    """
    if target.device.type == "cpu":
        q = query.detach().to("cpu", torch.float32).numpy()
        acc_np = np.zeros(target.shape[1:], dtype=np.float32)
        tmp = np.empty_like(acc_np)
        for d in range(target.shape[0]):
            np.subtract(target[d].detach().float().numpy(), q[d], out=tmp)
            np.multiply(tmp, tmp, out=tmp)
            acc_np += tmp
        return torch.from_numpy(acc_np)
    query = query.to(target.device, torch.float32)
    acc = torch.zeros(target.shape[1:], device=target.device, dtype=torch.float32)
    for d in range(target.shape[0]):
        diff = target[d].float() - query[d]
        acc.addcmul_(diff, diff)
    return acc


def distance_image(query: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """``(H, W)`` Euclidean distance from a ``(D,)`` query to every pixel of ``(D, H, W)``."""
    return squared_distance_image(query, target).sqrt_()


def best_match(
    query: torch.Tensor, target: torch.Tensor, mask: torch.Tensor | None = None
) -> tuple[tuple[int, int], float]:
    """The target pixel whose descriptor is nearest the query.

    Args:
        query: ``(D,)`` descriptor.
        target: ``(D, H, W)`` descriptor image.
        mask: Optional ``bool (H, W)``: search only there.

    Returns:
        ``((u, v), distance)``; distance is ``inf`` (pixel (-1, -1)) if the mask is empty.
    """
    dist = squared_distance_image(query, target)
    if mask is not None:
        dist.masked_fill_(~torch.as_tensor(mask, device=dist.device).bool(), float("inf"))
    flat = int(np.argmin(dist.numpy())) if dist.device.type == "cpu" else int(torch.argmin(dist))
    width = dist.shape[1]
    best = float(dist.view(-1)[flat])
    if not np.isfinite(best):
        return (-1, -1), float("inf")
    return (flat % width, flat // width), float(np.sqrt(best))


def distance_heatmap(query: torch.Tensor, target: torch.Tensor, kernel: float = 0.25):
    """``exp(-d / kernel)`` per pixel: 1 at identical descriptors, toward 0 far away."""
    return torch.exp(-distance_image(query, target) / kernel)


def descriptor_at(descriptors: torch.Tensor, uv: tuple[int, int]) -> torch.Tensor:
    """The ``(D,)`` descriptor at pixel ``(u, v)`` of a ``(D, H, W)`` image."""
    u, v = int(uv[0]), int(uv[1])
    _, height, width = descriptors.shape
    if not (0 <= u < width and 0 <= v < height):
        raise ValueError(f"pixel {(u, v)} lies outside the {width}x{height} image")
    return descriptors[:, v, u]


def pixel_to_world(
    uv: tuple[float, float], depth: np.ndarray, K: np.ndarray, T_world_camera: np.ndarray
) -> np.ndarray | None:
    """The world point seen at a pixel (the grasp point), or None without depth there.

    Args:
        uv: Pixel ``(u, v)``.
        depth: ``(H, W)`` depth in metres.
        K: 3x3 intrinsics.
        T_world_camera: 4x4 camera-to-world pose.
    """
    height, width = depth.shape
    col, row = int(round(uv[0])), int(round(uv[1]))
    if not (0 <= col < width and 0 <= row < height):
        return None
    z = np.asarray([depth[row, col]], dtype=np.float64)
    if not valid_depth(z).all():
        return None
    point = backproject(np.asarray([[uv[0], uv[1]]], np.float64), z, np.asarray(K, np.float64))
    return transform_points(np.asarray(T_world_camera, np.float64), point)[0]


def descriptors_to_rgb(descriptors: torch.Tensor) -> np.ndarray:
    """``uint8 (H, W, 3)`` picture of a ``(D, H, W)`` descriptor image.

    With D > 3 the three principal components are shown; each channel is
    stretched to [0, 255] over its 1st to 99th percentile.
    """
    dim, height, width = descriptors.shape
    x = descriptors.float().reshape(dim, -1).T  # (N, D)
    if dim > 3:
        x = x - x.mean(0, keepdim=True)
        sample = x[:: max(1, x.shape[0] // 20000)]
        _, _, V = torch.linalg.svd(sample, full_matrices=False)
        x = x @ V[:3].T
    elif dim < 3:
        x = torch.cat([x, x.new_zeros(x.shape[0], 3 - dim)], dim=1)
    sample = x[:: max(1, x.shape[0] // 20000)]
    low = torch.quantile(sample, 0.01, dim=0)
    high = torch.quantile(sample, 0.99, dim=0)
    x = ((x - low) / (high - low).clamp_min(1e-6)).clamp(0, 1)
    return (x.reshape(height, width, 3) * 255).round().to(torch.uint8).cpu().numpy()
