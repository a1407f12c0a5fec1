"""Learned frame featurisers: a trained DON's descriptors, and a contrastive CNN.

* ``masked-descriptor``: the descriptor image of a trained Dense Object Net under the object
  mask, summarised into a fixed-length vector (see :func:`masked_descriptor_summary`).
* ``contrastive``: a small CNN trained from scratch on the training sequences themselves by
  contrast between sequences (two frames of one sequence are a positive pair, frames of the
  other sequences in the batch are negatives; NT-Xent loss), so class discovery needs no
  ImageNet at any stage. See :class:`ContrastiveFeaturiser`.

Both are registered in :data:`cadon_viz.graph.features.FEATURISERS`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from cadon_viz.data import Frame
from cadon_viz.data.scene import evenly_spaced
from cadon_viz.graph.features import (
    Featuriser,
    FeaturiserConfig,
    FeaturiserError,
    crop_box,
    crops_tensor,
)

# --------------------------------------------------------------------------- masked descriptor


def masked_descriptor_summary(
    descriptors: torch.Tensor, mask: torch.Tensor, grid: int = 8
) -> torch.Tensor:
    """A fixed-length summary of a descriptor image under an object mask.

    The summary has four parts, concatenated:

    1. ``grid x grid`` masked mean descriptors over the square object window (the same
       window as :func:`cadon_viz.graph.features.crop_object`): each cell averages only the
       object's pixels in it, zero where the cell holds none. This keeps *where* on the
       object each descriptor lies, so two objects with the same descriptor histogram but a
       different layout (a can's top vs a book's spine) differ. ``D * grid**2`` values.
    2. The ``grid x grid`` mask coverage of the same cells (the silhouette, in [0, 1]):
       the shape, independent of the network. ``grid**2`` values.
    3. The mean and 4. the standard deviation of the descriptors over all mask pixels,
       each multiplied by ``grid`` so that these ``2 D`` values weigh in a Euclidean
       distance about as much as a whole grid of cells does: a view-robust, order-free
       part for when the layout changes with the viewpoint.

    Args:
        descriptors: ``(D, H, W)`` float descriptor image.
        mask: ``(H, W)`` bool object mask; an empty mask stands for the whole image.
        grid: Cells per side of the window.

    Returns:
        ``(D * grid**2 + grid**2 + 2 * D,)`` float32.
    """
    desc = descriptors.float()
    dim, height, width = desc.shape
    m = mask.to(desc.device, torch.bool)
    if not bool(m.any()):
        m = torch.ones_like(m)
    top, left, side = crop_box(m.cpu().numpy(), pad=0.1)
    mf = m.float()
    stacked = torch.cat([desc * mf, mf[None]])  # (D + 1, H, W)
    window = desc.new_zeros((dim + 1, side, side))
    y0, x0 = max(top, 0), max(left, 0)
    y1, x1 = min(top + side, height), min(left + side, width)
    window[:, y0 - top : y1 - top, x0 - left : x1 - left] = stacked[:, y0:y1, x0:x1]
    pooled = F.adaptive_avg_pool2d(window[None], grid)[0]
    cover = pooled[dim]
    cells = torch.where(cover > 0, pooled[:dim] / cover.clamp_min(1e-12), torch.zeros_like(cover))
    inside = desc[:, m]  # (D, N)
    mean = inside.mean(1)
    std = inside.std(1, unbiased=False)
    return torch.cat([cells.flatten(), cover.flatten(), grid * mean, grid * std])


class MaskedDescriptorFeaturiser(Featuriser):
    """A trained DON's descriptors under the object mask (:func:`masked_descriptor_summary`).

    Args:
        model: A loaded :class:`cadon_viz.model.infer.DescriptorModel`.
        grid: Cells per side of the summary grid.
        batch_size: Frames per forward pass.
    """

    name = "masked-descriptor"

    def __init__(self, model, grid: int = 8, batch_size: int = 32):
        self.model = model
        self.grid = grid
        self.batch_size = batch_size
        d = int(model.descriptor_dim)
        self.dim = d * grid * grid + grid * grid + 2 * d

    def __call__(self, rgbs, masks) -> np.ndarray:
        out = np.zeros((len(rgbs), self.dim), np.float32)
        by_shape: dict[tuple[int, ...], list[int]] = {}
        for i, rgb in enumerate(rgbs):
            by_shape.setdefault(tuple(np.shape(rgb)), []).append(i)
        for idx in by_shape.values():
            for s in range(0, len(idx), self.batch_size):
                chunk = idx[s : s + self.batch_size]
                images = np.stack([np.asarray(rgbs[i], np.uint8) for i in chunk])
                descriptors = self.model.describe(images)
                for j, i in enumerate(chunk):
                    mask = torch.from_numpy(np.array(masks[i], dtype=bool))
                    summary = masked_descriptor_summary(descriptors[j], mask, self.grid)
                    out[i] = summary.cpu().numpy()
        return out


def make_masked_descriptor(config: FeaturiserConfig) -> Featuriser:
    """Factory: loads the DON checkpoint ``config.weights`` (run folder, stem or file).

    ``config.crop_size`` sets the summary grid side (default 8).

    Raises:
        FeaturiserError: without weights, or for a missing or unreadable checkpoint.
    """
    from cadon_viz.model.checkpoint import CheckpointError
    from cadon_viz.model.infer import DescriptorModel

    if config.weights is None:
        raise FeaturiserError(
            "masked-descriptor needs a trained DON: pass --weights RUN_DIR (or its "
            "model.safetensors)"
        )
    path = Path(config.weights)
    if not path.exists() and not path.with_name(path.name + ".json").is_file():
        raise FeaturiserError(f"{path}: DON checkpoint does not exist")
    try:
        model = DescriptorModel.load(path, device=config.device)
    except (CheckpointError, RuntimeError, ValueError, KeyError) as e:
        raise FeaturiserError(f"{path}: cannot load a DON checkpoint ({e})") from None
    return MaskedDescriptorFeaturiser(model, config.crop_size or 8, config.batch_size)


# --------------------------------------------------------------------------- contrastive CNN


@dataclass(frozen=True)
class ContrastiveConfig:
    """Shape and training schedule of the contrastive CNN.

    Attributes:
        size: Side of the masked object crop the network sees.
        width: Channels of the first conv layer (doubled twice further down).
        embed_dim: Backbone embedding size (what the featuriser returns).
        proj_dim: Projection head output (used only by the loss).
        steps: Optimiser steps.
        sequences_per_batch: Sequences per step, two frames each (capped at the count).
        lr: Peak AdamW learning rate (linear warm-up over 10% of the steps, then cosine).
        weight_decay: AdamW weight decay.
        temperature: NT-Xent temperature.
        frames_per_sequence: At most this many evenly spread frames of a sequence are used.
        grey_prob: Probability that an augmented view is turned grey (0: colour always kept).
        threads: Torch CPU threads while training (restored afterwards).
        seed: Seed of the initial weights, the batches and the augmentation.
    """

    size: int = 64
    width: int = 16
    embed_dim: int = 128
    proj_dim: int = 64
    steps: int = 150
    sequences_per_batch: int = 32
    lr: float = 3e-3
    weight_decay: float = 1e-4
    temperature: float = 0.1
    frames_per_sequence: int = 24
    grey_prob: float = 0.5
    threads: int = 1
    seed: int = 0


def _conv_block(c_in: int, c_out: int, stride: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1, bias=False),
        nn.GroupNorm(min(8, c_out), c_out),
        nn.ReLU(inplace=True),
    )


class SmallEncoder(nn.Module):
    """Four 3x3 conv blocks (strides 2, 2, 2, 1) and global average pooling.

    Args:
        width: Channels of the first block.
        embed_dim: Output channels (the embedding size).
    """

    def __init__(self, width: int = 16, embed_dim: int = 128):
        super().__init__()
        self.layers = nn.Sequential(
            _conv_block(3, width, 2),
            _conv_block(width, 2 * width, 2),
            _conv_block(2 * width, 4 * width, 2),
            _conv_block(4 * width, embed_dim, 1),
        )

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """``(B, 3, S, S)`` crops in [0, 1] -> ``(B, embed_dim)``."""
        return self.layers((images - 0.5) * 4.0).mean(dim=(2, 3))


def _uniform(n: int, low: float, high: float, gen: torch.Generator) -> torch.Tensor:
    return low + (high - low) * torch.rand(n, generator=gen)


def augment(crops: torch.Tensor, gen: torch.Generator, grey_prob: float = 0.0) -> torch.Tensor:
    """Light, batched augmentation of masked object crops (background stays zero).

    A random crop of 70-100% of the side at a random offset, a horizontal flip with
    probability 1/2, brightness, contrast and saturation factors in [0.75, 1.25], a
    per-channel gain in [0.95, 1.05] and, with probability ``grey_prob``, a grey view.
    Greying forces the network to use shape as well as colour: on cans-books it lifts
    K = 2 category accuracy from about 0.5 to about 0.83 (instance accuracy stays near 0.7);
    on data whose classes differ only in colour it should be 0.

    Args:
        crops: ``(B, 3, S, S)`` float in [0, 1].
        gen: Source of all randomness.

    Returns:
        ``(B, 3, S, S)`` float in [0, 1].
    """
    b = crops.shape[0]
    scale = _uniform(b, 0.7, 1.0, gen)
    flip = torch.where(torch.rand(b, generator=gen) < 0.5, -1.0, 1.0)
    tx = (1 - scale) * _uniform(b, -1.0, 1.0, gen)
    ty = (1 - scale) * _uniform(b, -1.0, 1.0, gen)
    theta = torch.zeros(b, 2, 3)
    theta[:, 0, 0], theta[:, 0, 2] = scale * flip, tx
    theta[:, 1, 1], theta[:, 1, 2] = scale, ty
    grid = F.affine_grid(theta.to(crops.device), list(crops.shape), align_corners=False)
    x = F.grid_sample(crops, grid, mode="bilinear", padding_mode="zeros", align_corners=False)
    alpha = (x.amax(1, keepdim=True) > 1 / 255).float()
    area = alpha.sum(dim=(2, 3), keepdim=True).clamp_min(1.0)

    def factor(low: float, high: float, shape: tuple[int, ...]) -> torch.Tensor:
        n = int(np.prod(shape))
        return _uniform(n, low, high, gen).view(shape).to(crops.device)

    x = x * factor(0.75, 1.25, (b, 1, 1, 1)) * factor(0.95, 1.05, (b, 3, 1, 1))
    mean = (x * alpha).sum(dim=(2, 3), keepdim=True) / area
    x = (x - mean) * factor(0.75, 1.25, (b, 1, 1, 1)) + mean
    grey = x.mean(1, keepdim=True)
    keep = (torch.rand(b, generator=gen) >= grey_prob).float().view(b, 1, 1, 1).to(x.device)
    x = grey + (x - grey) * factor(0.75, 1.25, (b, 1, 1, 1)) * keep
    return (x * alpha).clamp(0.0, 1.0)


def nt_xent(z1: torch.Tensor, z2: torch.Tensor, temperature: float) -> torch.Tensor:
    """NT-Xent (InfoNCE over ``2B`` items): ``z1[i]`` and ``z2[i]`` are the positive pair.

    Args:
        z1: ``(B, P)`` projections of the first frames.
        z2: ``(B, P)`` projections of the second frames.
        temperature: Softmax temperature.

    Returns:
        Scalar mean cross-entropy of picking the positive among the other ``2B - 1``.
    """
    n = z1.shape[0]
    z = F.normalize(torch.cat([z1, z2]), dim=1)
    logits = (z @ z.T) / temperature
    eye = torch.eye(2 * n, dtype=torch.bool, device=z.device)
    logits = logits.masked_fill(eye, float("-inf"))
    target = torch.cat([torch.arange(n, 2 * n), torch.arange(n)]).to(z.device)
    return F.cross_entropy(logits, target)


def sample_pairs(
    starts: torch.Tensor, counts: torch.Tensor, k: int, gen: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """Two distinct frames (one if it has only one) from each of ``k`` distinct sequences.

    Args:
        starts: ``(S,)`` int64 index of each sequence's first frame.
        counts: ``(S,)`` int64 frames per sequence (>= 1).
        k: Sequences to draw (at most ``S``).
        gen: Random generator.

    Returns:
        ``(k,)`` and ``(k,)`` frame indices.
    """
    seqs = torch.randperm(len(starts), generator=gen)[:k]
    c = counts[seqs]
    a = (torch.rand(k, generator=gen) * c).long().clamp_max(c - 1)
    b = (a + 1 + (torch.rand(k, generator=gen) * (c - 1)).long()) % c
    return starts[seqs] + a, starts[seqs] + b


def train_contrastive(
    crops: torch.Tensor, counts: torch.Tensor, config: ContrastiveConfig, device: str = "cpu"
) -> tuple[SmallEncoder, list[float]]:
    """Trains encoder + projection head by contrast between sequences.

    Args:
        crops: ``uint8 (N, 3, S, S)`` crops, the frames of each sequence contiguous.
        counts: ``(num_sequences,)`` frames per sequence, in order (each >= 1, sum N).
        config: Network and schedule.
        device: Torch device.

    Returns:
        The trained encoder (eval mode) and the loss of every step.
    """
    counts = counts.long()
    starts = torch.cumsum(counts, 0) - counts
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(config.seed)
        encoder = SmallEncoder(config.width, config.embed_dim)
        head = nn.Sequential(
            nn.Linear(config.embed_dim, config.embed_dim), nn.ReLU(inplace=True),
            nn.Linear(config.embed_dim, config.proj_dim),
        )
    encoder, head = encoder.to(device).train(), head.to(device).train()
    params = list(encoder.parameters()) + list(head.parameters())
    opt = torch.optim.AdamW(params, lr=config.lr, weight_decay=config.weight_decay)
    warm = max(1, config.steps // 10)

    def lr_at(step: int) -> float:
        if step < warm:
            return (step + 1) / warm
        return 0.5 * (1 + np.cos(np.pi * (step - warm) / max(1, config.steps - warm)))

    sched = torch.optim.lr_scheduler.LambdaLR(opt, lr_at)
    gen = torch.Generator().manual_seed(config.seed)
    k = min(config.sequences_per_batch, len(counts))
    losses = []
    for _ in range(config.steps):
        ia, ib = sample_pairs(starts, counts, k, gen)
        xa = augment(crops[ia].to(device).float() / 255.0, gen, config.grey_prob)
        xb = augment(crops[ib].to(device).float() / 255.0, gen, config.grey_prob)
        loss = nt_xent(head(encoder(xa)), head(encoder(xb)), config.temperature)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
        losses.append(float(loss.detach()))
    return encoder.eval(), losses


class ContrastiveFeaturiser(Featuriser):
    """A small CNN trained in :meth:`fit` by contrast between sequences (no ImageNet).

    :meth:`fit` crops every used frame once (``frames_per_sequence`` per sequence), then
    trains :class:`SmallEncoder` + a 2-layer projection head with NT-Xent on pairs of
    augmented frames of the same sequence against the other sequences of the batch.
    ``__call__`` returns the L2-normalised backbone embedding (not the projection) of the
    un-augmented crop. Deterministic for a seed and thread count.

    Args:
        config: Network and schedule.
        batch_size: Frames per forward pass when featurising.
        device: Torch device.
    """

    name = "contrastive"

    def __init__(self, config: ContrastiveConfig = ContrastiveConfig(), batch_size: int = 32,
                 device: str = "cpu"):
        self.config = config
        self.dim = config.embed_dim
        self.batch_size = batch_size
        self.device = device
        self.encoder: SmallEncoder | None = None
        self.losses: list[float] = []

    def fit(self, sequences: Sequence[Sequence[Frame]]) -> None:
        """Trains on the given sequences (at least two non-empty ones), from scratch."""
        used = [evenly_spaced(s, self.config.frames_per_sequence) for s in sequences if len(s)]
        if len(used) < 2:
            raise FeaturiserError("contrastive needs at least two non-empty sequences to fit")
        crops = [
            (crops_tensor([f.rgb() for f in s], [f.mask() for f in s], self.config.size) * 255)
            .round().to(torch.uint8)
            for s in used
        ]
        counts = torch.tensor([len(s) for s in used])
        threads = torch.get_num_threads()
        try:
            torch.set_num_threads(max(1, self.config.threads))
            self.encoder, self.losses = train_contrastive(
                torch.cat(crops), counts, self.config, self.device
            )
        finally:
            torch.set_num_threads(threads)

    def __call__(self, rgbs, masks) -> np.ndarray:
        if self.encoder is None:
            raise FeaturiserError("contrastive featuriser used before fit(sequences)")
        out = []
        for s in range(0, len(rgbs), self.batch_size):
            end = s + self.batch_size
            x = crops_tensor(rgbs[s:end], masks[s:end], self.config.size).to(self.device)
            with torch.inference_mode():
                out.append(F.normalize(self.encoder(x), dim=1).float().cpu())
        return torch.cat(out).numpy() if out else np.zeros((0, self.dim), np.float32)


def make_contrastive(config: FeaturiserConfig) -> Featuriser:
    """Factory: default schedule, ``config.seed``; ``config.crop_size`` sets the crop side."""
    net = replace(ContrastiveConfig(), seed=config.seed, size=config.crop_size or 64)
    return ContrastiveFeaturiser(net, config.batch_size, config.device)
