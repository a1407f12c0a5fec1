"""Training augmentation, batched in torch and consistent across images, masks
and correspondence pixels.

A geometric augmentation is a per-image 2x3 affine map ``M`` taking a pixel
``(u, v)`` of the original image to its place ``M @ (u, v, 1)`` in the
augmented one (random scale about a random crop centre, rotation, optional
mirror flip). Images are resampled through the inverse map; correspondence
pixels are moved through ``M`` and dropped if they leave the image. The object
mask is warped the same way, and the background (including any area the warp
brought in from outside the image) is replaced by random colours, gradients,
noise or textures. Colour jitter comes last.

Mirror flips are off by default: they teach the network that an object and
its mirror image share descriptors, which blurs left from right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F

from cadon_viz.geometry import in_image
from cadon_viz.model.correspondences import Correspondences, PixelPairs


@dataclass(frozen=True)
class AugmentConfig:
    """Strengths of each augmentation (0 turns one off).

    Attributes:
        background: Probability of replacing an image's background.
        brightness: Maximum relative brightness change.
        contrast: Maximum relative contrast change.
        saturation: Maximum relative saturation change.
        channel_gain: Maximum relative per-channel gain (a hue shift).
        scale: Maximum zoom factor; scales are drawn log-uniformly in ``[1/scale, scale]``.
        shift: Maximum crop centre offset, as a fraction of the image size.
        rotation_deg: Maximum in-plane rotation.
        flip: Probability of a horizontal mirror flip.
    """

    background: float = 0.8
    brightness: float = 0.2
    contrast: float = 0.2
    saturation: float = 0.2
    channel_gain: float = 0.05
    scale: float = 1.2
    shift: float = 0.1
    rotation_deg: float = 15.0
    flip: float = 0.0


def _uniform(n: int, low: float, high: float, like: torch.Tensor, generator) -> torch.Tensor:
    r = torch.rand(n, generator=generator, device=like.device, dtype=torch.float32)
    return low + (high - low) * r


# --------------------------------------------------------------------------- geometry


def random_affine(
    n: int, height: int, width: int, config: AugmentConfig, like: torch.Tensor, generator=None
) -> torch.Tensor:
    """``(n, 2, 3)`` random maps from original to augmented pixel coordinates."""
    log_s = math.log(max(config.scale, 1.0))
    scale = torch.exp(_uniform(n, -log_s, log_s, like, generator))
    angle = torch.deg2rad(_uniform(n, -config.rotation_deg, config.rotation_deg, like, generator))
    flip = torch.where(_uniform(n, 0, 1, like, generator) < config.flip, -1.0, 1.0)
    shift = torch.stack(
        [_uniform(n, -config.shift, config.shift, like, generator) * width,
         _uniform(n, -config.shift, config.shift, like, generator) * height], dim=-1
    )
    centre = like.new_tensor([(width - 1) / 2.0, (height - 1) / 2.0]).float()
    cos, sin = torch.cos(angle) * scale, torch.sin(angle) * scale
    linear = torch.stack(
        [torch.stack([cos * flip, -sin], -1), torch.stack([sin * flip, cos], -1)], dim=-2
    )  # (n, 2, 2): rotate(scale(flip(x)))
    offset = centre + shift - (linear @ centre)
    return torch.cat([linear, offset[..., None]], dim=-1)


def invert_affine(M: torch.Tensor) -> torch.Tensor:
    """Inverse of ``(..., 2, 3)`` affine maps."""
    A_inv = torch.linalg.inv(M[..., :2])
    return torch.cat([A_inv, -(A_inv @ M[..., 2:])], dim=-1)


def apply_affine(M: torch.Tensor, uv: torch.Tensor) -> torch.Tensor:
    """``M @ (u, v, 1)`` for ``(N, 2, 3)`` maps and ``(N, 2)`` points (one map per point)."""
    return (M[:, :, :2] @ uv[..., None]).squeeze(-1) + M[:, :, 2]


def warp_images(images: torch.Tensor, M: torch.Tensor, mode: str = "bilinear") -> torch.Tensor:
    """Resamples ``(n, C, H, W)`` images so original pixel ``p`` lands at ``M p``.

    Areas that come from outside the original image are 0.
    """
    n, _, height, width = images.shape
    inverse = invert_affine(M.float())
    v, u = torch.meshgrid(
        torch.arange(height, device=images.device, dtype=torch.float32),
        torch.arange(width, device=images.device, dtype=torch.float32),
        indexing="ij",
    )
    dest = torch.stack([u, v, torch.ones_like(u)], dim=-1).reshape(1, -1, 3)
    src = dest @ inverse.transpose(1, 2)  # (n, H*W, 2)
    scale = src.new_tensor([2.0 / max(width - 1, 1), 2.0 / max(height - 1, 1)])
    grid = (src * scale - 1.0).reshape(n, height, width, 2)
    out = F.grid_sample(
        images.float(), grid, mode=mode, padding_mode="zeros", align_corners=True
    )
    return out.to(images.dtype)


def warp_pairs(
    pairs: PixelPairs, M_a: torch.Tensor, M_b: torch.Tensor, height: int, width: int
) -> PixelPairs:
    """Moves pixel pairs through their pair's maps; drops pairs that leave the image."""
    uv_a = apply_affine(M_a[pairs.pair], pairs.uv_a)
    uv_b = apply_affine(M_b[pairs.pair], pairs.uv_b)
    keep = in_image(uv_a, height, width) & in_image(uv_b, height, width)
    return PixelPairs(uv_a[keep], uv_b[keep], pairs.pair[keep])


def warp_correspondences(
    corr: Correspondences, M_a: torch.Tensor, M_b: torch.Tensor, height: int, width: int
) -> Correspondences:
    """:func:`warp_pairs` on every set of pairs in ``corr`` (pasted weights follow theirs)."""
    pasted, weight = corr.nonmatch_pasted, corr.pasted_weight
    if pasted is not None:
        uv_a = apply_affine(M_a[pasted.pair], pasted.uv_a)
        uv_b = apply_affine(M_b[pasted.pair], pasted.uv_b)
        keep = in_image(uv_a, height, width) & in_image(uv_b, height, width)
        pasted = PixelPairs(uv_a[keep], uv_b[keep], pasted.pair[keep])
        weight = None if weight is None else weight[keep]
    return Correspondences(
        warp_pairs(corr.matches, M_a, M_b, height, width),
        warp_pairs(corr.nonmatch_object, M_a, M_b, height, width),
        warp_pairs(corr.nonmatch_background, M_a, M_b, height, width),
        corr.num_pairs,
        pasted,
        weight,
    )


# --------------------------------------------------------------------------- appearance


def random_backgrounds(
    n: int, height: int, width: int, like: torch.Tensor, generator=None
) -> torch.Tensor:
    """``(n, 3, H, W)`` backgrounds in ``[0, 1]``: solid colours, gradients, noise, textures."""
    dev = like.device

    def rand(*shape: int) -> torch.Tensor:
        return torch.rand(*shape, generator=generator, device=dev)

    c0, c1 = rand(n, 3, 1, 1), rand(n, 3, 1, 1)
    v, u = torch.meshgrid(
        torch.linspace(0, 1, height, device=dev), torch.linspace(0, 1, width, device=dev),
        indexing="ij",
    )
    theta = rand(n, 1, 1) * 2 * math.pi
    ramp = (torch.cos(theta) * u + torch.sin(theta) * v)[:, None]  # (n, 1, H, W)
    ramp = (ramp - ramp.amin((2, 3), keepdim=True)) / (
        ramp.amax((2, 3), keepdim=True) - ramp.amin((2, 3), keepdim=True)
    ).clamp_min(1e-6)
    gradient = c0 + (c1 - c0) * ramp
    noise = (c0 + 0.5 * (rand(n, 3, height, width) - 0.5)).clamp(0, 1)
    cells = rand(n, 3, max(height // 16, 2), max(width // 16, 2))
    texture = F.interpolate(cells, size=(height, width), mode="bicubic", align_corners=False)
    choices = torch.stack([c0.expand(n, 3, height, width), gradient, noise, texture.clamp(0, 1)])
    kind = torch.randint(0, 4, (n,), generator=generator, device=dev)
    return choices[kind, torch.arange(n, device=dev)]


def randomize_background(
    images: torch.Tensor, masks: torch.Tensor, probability: float, generator=None
) -> torch.Tensor:
    """Replaces pixels outside ``masks`` ``(n, H, W)`` with random backgrounds.

    Each image is changed with ``probability``; ``images`` are ``(n, 3, H, W)`` in [0, 1].
    """
    n, _, height, width = images.shape
    if probability <= 0:
        return images
    chosen = torch.rand(n, generator=generator, device=images.device) < probability
    background = random_backgrounds(n, height, width, images, generator).to(images.dtype)
    replace = (~masks.bool())[:, None] & chosen[:, None, None, None]
    return torch.where(replace, background, images)


def color_jitter(images: torch.Tensor, config: AugmentConfig, generator=None) -> torch.Tensor:
    """Random brightness, contrast, saturation and per-channel gain, clamped to [0, 1]."""
    n = images.shape[0]

    def factor(strength: float, *shape: int) -> torch.Tensor:
        r = torch.rand(n, *shape, generator=generator, device=images.device)
        return (1.0 + strength * (2 * r - 1)).to(images.dtype)

    gray = (images * images.new_tensor([0.299, 0.587, 0.114]).view(1, 3, 1, 1)).sum(
        1, keepdim=True
    )
    out = gray + (images - gray) * factor(config.saturation, 1, 1, 1)
    mean = gray.mean((2, 3), keepdim=True)
    out = mean + (out - mean) * factor(config.contrast, 1, 1, 1)
    out = out * factor(config.brightness, 1, 1, 1) * factor(config.channel_gain, 3, 1, 1)
    return out.clamp(0, 1)


def augment_images(
    images: torch.Tensor, masks: torch.Tensor, config: AugmentConfig, generator=None
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Geometric warp, background randomisation and colour jitter of a batch.

    Args:
        images: ``float (n, 3, H, W)`` in [0, 1].
        masks: ``bool (n, H, W)`` object masks.
        config: Augmentation strengths.
        generator: Random generator on the images' device.

    Returns:
        Augmented images, warped masks, and the ``(n, 2, 3)`` maps used.
    """
    n, _, height, width = images.shape
    M = random_affine(n, height, width, config, images, generator)
    warped = warp_images(images, M)
    warped_masks = warp_images(masks[:, None].float(), M, mode="nearest")[:, 0] > 0.5
    out = randomize_background(warped, warped_masks, config.background, generator)
    return color_jitter(out, config, generator), warped_masks, M


def augment_pairs(
    images_a: torch.Tensor, masks_a: torch.Tensor,
    images_b: torch.Tensor, masks_b: torch.Tensor,
    corr: Correspondences, config: AugmentConfig, generator=None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, Correspondences]:
    """Augments both images of every pair independently and moves ``corr`` with them.

    Returns:
        ``(images_a, masks_a, images_b, masks_b, corr)`` after augmentation.
    """
    height, width = images_a.shape[-2:]
    both = torch.cat([images_a, images_b])
    both_masks = torch.cat([masks_a, masks_b])
    out, out_masks, M = augment_images(both, both_masks, config, generator)
    p = images_a.shape[0]
    corr = warp_correspondences(corr, M[:p], M[p:], height, width)
    return out[:p], out_masks[:p], out[p:], out_masks[p:], corr
