"""Inference API: describe, best match, heatmap, grasp point, PCA picture."""

from __future__ import annotations

import statistics
import time

import numpy as np
import pytest
import torch

from cadon_viz.geometry import intrinsics_from_fov, look_at
from cadon_viz.model.descriptor_rgb import descriptors_to_rgb
from cadon_viz.model.infer import DescriptorModel
from cadon_viz.model.network import DenseObjectNet, NetworkConfig
from cadon_viz.model.query import best_match, descriptor_at, distance_heatmap, pixel_to_world
from cadon_viz.testing.textured import OBJECT_CENTER, OBJECT_RADIUS, render


def _planted(h=48, w=64, d=5):
    g = torch.Generator().manual_seed(0)
    target = torch.rand(d, h, w, generator=g) + 2.0
    query = torch.zeros(d)
    target[:, 30, 17] = 0.01  # nearest
    target[:, 5, 60] = 0.02  # second nearest
    return query, target


def test_best_match_whole_image_and_within_mask():
    query, target = _planted()
    (u, v), dist = best_match(query, target)
    assert (u, v) == (17, 30) and dist == pytest.approx(0.01 * np.sqrt(5), rel=1e-4)
    mask = torch.zeros(48, 64, dtype=torch.bool)
    mask[:20, 40:] = True
    assert best_match(query, target, mask)[0] == (60, 5)
    assert best_match(query, target, torch.zeros_like(mask)) == ((-1, -1), float("inf"))
    assert torch.equal(descriptor_at(target, (17, 30)), target[:, 30, 17])
    with pytest.raises(ValueError, match="outside"):
        descriptor_at(target, (64, 0))


def test_heatmap_peaks_at_the_match():
    query, target = _planted()
    heat = distance_heatmap(query, target, kernel=0.5)
    assert heat.shape == (48, 64)
    assert heat.argmax().item() == 30 * 64 + 17
    assert 0 < heat.min() and heat.max() <= 1


def test_best_match_at_640x480_is_fast():
    target = torch.rand(5, 480, 640)
    query = target[:, 100, 200].clone()
    best_match(query, target)
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        (u, v), _ = best_match(query, target)
        times.append(time.perf_counter() - t0)
    assert (u, v) == (200, 100)
    # a few ms on an idle core (bench/describe.py reports it); lenient for a busy CI box
    assert statistics.median(times) < 0.2


def test_pixel_to_world_hits_the_sphere_surface():
    K = intrinsics_from_fov(64, 48, 50.0)
    T = look_at(np.array([0.45, 0.1, 0.3]), OBJECT_CENTER)
    r = render(K, T, 64, 48, occluder=False, floor=False)
    rows, cols = np.nonzero(r.mask)
    for row, col in list(zip(rows, cols, strict=True))[::37]:
        p = pixel_to_world((float(col), float(row)), r.depth, K, T)
        assert abs(np.linalg.norm(p - OBJECT_CENTER) - OBJECT_RADIUS) < 1e-4
    empty = np.nonzero(~r.mask)
    assert pixel_to_world((float(empty[1][0]), float(empty[0][0])), r.depth, K, T) is None
    assert pixel_to_world((100.0, 5.0), r.depth, K, T) is None


def test_describe_accepts_uint8_and_float_and_runs_fp32_on_cpu():
    net = DenseObjectNet(NetworkConfig(backbone="resnet18", descriptor_dim=4, imagenet=False))
    model = DescriptorModel.wrap(net, "cpu")
    images = torch.randint(0, 256, (2, 40, 56, 3), dtype=torch.uint8)
    a = model.describe(images)
    b = model.describe(images.permute(0, 3, 1, 2).float() / 255.0)
    assert a.shape == (2, 4, 40, 56) and a.dtype == torch.float32
    assert torch.allclose(a, b, atol=1e-5)
    assert model.describe(images[0].numpy()).shape == (1, 4, 40, 56)
    picture = descriptors_to_rgb(a[0])
    assert picture.shape == (40, 56, 3) and picture.dtype == np.uint8
    assert descriptors_to_rgb(a[0, :2]).shape == (40, 56, 3)
