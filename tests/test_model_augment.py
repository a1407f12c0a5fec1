"""Augmentation keeps images, masks and correspondence pixels consistent."""

from __future__ import annotations

import torch

from cadon_viz.model.augment import (
    AugmentConfig,
    augment_pairs,
    color_jitter,
    random_affine,
    randomize_background,
    warp_images,
    warp_pairs,
)
from cadon_viz.model.correspondences import Correspondences, PixelPairs
from cadon_viz.model.loss import gather_descriptors

H, W = 60, 80
GEOMETRIC = AugmentConfig(background=0.0, brightness=0.0, contrast=0.0, saturation=0.0,
                          channel_gain=0.0, scale=1.3, shift=0.15, rotation_deg=30.0, flip=0.5)


def coordinate_images(n: int) -> torch.Tensor:
    """Images whose channels are u / W, v / H and a constant: pixel positions as colour."""
    v, u = torch.meshgrid(torch.arange(H).float(), torch.arange(W).float(), indexing="ij")
    image = torch.stack([u / W, v / H, torch.full_like(u, 0.5)])
    return image.unsqueeze(0).repeat(n, 1, 1, 1)


def decode(images: torch.Tensor, index: torch.Tensor, uv: torch.Tensor) -> torch.Tensor:
    colour = gather_descriptors(images, index, uv)
    return colour[:, :2] * torch.tensor([W, H])


def interior_points(n: int, g: torch.Generator) -> torch.Tensor:
    """Random points away from the border (bilinear sampling there mixes in padding)."""
    return 2 + torch.rand(n, 2, generator=g) * torch.tensor([W - 5.0, H - 5.0])


def test_warped_points_land_where_their_pixels_went():
    g = torch.Generator().manual_seed(0)
    images = coordinate_images(4)
    M = random_affine(4, H, W, GEOMETRIC, images, g)
    warped = warp_images(images, M)
    uv = interior_points(400, g)
    identity = torch.tensor([[1.0, 0, 0], [0, 1.0, 0]]).expand(4, 2, 3)
    moved = warp_pairs(PixelPairs(uv, uv.clone(), torch.arange(400) % 4), M, identity, H, W)
    assert 50 < len(moved) < 400  # some left the image
    inner = ((moved.uv_a > 1) & (moved.uv_a < torch.tensor([W - 2.0, H - 2.0]))).all(1)
    seen = decode(warped, moved.pair[inner], moved.uv_a[inner])
    assert (seen - moved.uv_b[inner]).abs().max() < 0.05  # uv_b kept the original place


def test_augmented_pairs_stay_matched():
    g = torch.Generator().manual_seed(1)
    n = 3
    images = coordinate_images(n)
    masks = torch.ones(n, H, W, dtype=torch.bool)
    uv = interior_points(900, g)
    pairs = PixelPairs(uv, uv.clone(), torch.arange(900) % n)  # same pixel in A and B
    empty = PixelPairs(uv[:0], uv[:0], pairs.pair[:0])
    corr = Correspondences(pairs, empty, empty, n)
    config = AugmentConfig(brightness=0.0, contrast=0.0, saturation=0.0, channel_gain=0.0,
                           scale=1.3, shift=0.15, rotation_deg=30.0, flip=0.5)
    ia, ma, ib, mb, out = augment_pairs(images, masks, images.clone(), masks, corr, config, g)
    m = out.matches
    assert len(m) > 100
    assert not torch.allclose(m.uv_a, m.uv_b)  # A and B were transformed differently
    inner = (((m.uv_a > 1) & (m.uv_a < torch.tensor([W - 2.0, H - 2.0])))
             & ((m.uv_b > 1) & (m.uv_b < torch.tensor([W - 2.0, H - 2.0])))).all(1)
    seen_a = decode(ia, m.pair[inner], m.uv_a[inner])
    seen_b = decode(ib, m.pair[inner], m.uv_b[inner])
    assert (seen_a - seen_b).abs().max() < 0.05
    col, row = m.uv_a.round().long().T
    assert ma[m.pair, row, col].all()  # matched pixels are still on the warped mask
    col, row = m.uv_b.round().long().T
    assert mb[m.pair, row, col].all()


def test_background_randomisation_keeps_the_object():
    g = torch.Generator().manual_seed(2)
    images = torch.full((8, 3, H, W), 0.5)
    masks = torch.zeros(8, H, W, dtype=torch.bool)
    masks[:, 20:40, 30:50] = True
    out = randomize_background(images, masks, 1.0, g)
    assert torch.equal(out[:, :, 20:40, 30:50], images[:, :, 20:40, 30:50])
    assert (out[:, :, ~masks[0]] != 0.5).any(dim=(1, 2)).all()  # every background changed
    assert out.min() >= 0 and out.max() <= 1


def test_color_jitter_stays_in_range_and_changes_colours():
    g = torch.Generator().manual_seed(3)
    images = torch.rand(4, 3, H, W, generator=g)
    out = color_jitter(images, AugmentConfig(brightness=0.5, contrast=0.5, saturation=0.5), g)
    assert out.shape == images.shape and out.min() >= 0 and out.max() <= 1
    assert not torch.allclose(out, images)
