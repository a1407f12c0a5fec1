"""Query-time consistency rules against brute force and hand-made descriptor images."""

from __future__ import annotations

import torch

from cadon_viz.model.query import (
    best_match,
    cycle_consistent_match,
    nearest_pixels,
    patch_distance_image,
    patch_match,
    squared_distance_image,
)


def test_nearest_pixels_come_nearest_first():
    target = torch.tensor([[[5.0, 1.0, 3.0], [0.5, 4.0, 2.0]]])  # (1, 2, 3)
    got = nearest_pixels(torch.tensor([0.0]), target, 3).tolist()
    assert got == [[0, 1], [1, 0], [2, 1]]


def test_one_candidate_is_the_plain_best_match():
    g = torch.Generator().manual_seed(0)
    source, target = torch.randn(4, 9, 11, generator=g), torch.randn(4, 7, 8, generator=g)
    for uv in [(0, 0), (5, 3), (10, 8)]:
        plain, _ = best_match(source[:, uv[1], uv[0]], target)
        assert cycle_consistent_match(source, uv, target, k=1)[0] == plain


def test_the_cycle_rejects_a_match_that_belongs_to_another_source_pixel():
    source = torch.full((1, 1, 4), 10.0)
    source[0, 0, 0], source[0, 0, 1] = 0.0, 0.11  # the query, and a look-alike beside it
    target = torch.full((1, 1, 5), 10.0)
    target[0, 0, 2] = 0.1    # nearest the query, but nearer still to the look-alike
    target[0, 0, 4] = -0.15  # a bit farther, and its own best match is the query
    assert best_match(source[:, 0, 0], target)[0] == (2, 0)
    (u, v), cycle = cycle_consistent_match(source, (0, 0), target, k=3)
    assert (u, v) == (4, 0) and cycle == 0.0


def brute_patch(source, uv, target, radius, step):
    _, h, w = source.shape
    _, th, tw = target.shape
    out = torch.zeros(th, tw)
    for dv in range(-radius, radius + 1):
        for du in range(-radius, radius + 1):
            sv = min(max(uv[1] + dv * step, 0), h - 1)
            su = min(max(uv[0] + du * step, 0), w - 1)
            q = source[:, sv, su]
            for tv in range(th):
                for tu in range(tw):
                    pv = min(max(tv + dv * step, 0), th - 1)
                    pu = min(max(tu + du * step, 0), tw - 1)
                    out[tv, tu] += ((target[:, pv, pu] - q) ** 2).sum()
    return out


def test_patch_distance_matches_brute_force():
    g = torch.Generator().manual_seed(1)
    source, target = torch.randn(3, 5, 6, generator=g), torch.randn(3, 4, 5, generator=g)
    for uv, radius, step in [((3, 2), 1, 1), ((0, 4), 1, 2), ((5, 0), 2, 1)]:
        got = patch_distance_image(source, uv, target, radius, step)
        assert torch.allclose(got, brute_patch(source, uv, target, radius, step), atol=1e-4)


def test_a_patch_of_one_pixel_is_the_squared_distance():
    g = torch.Generator().manual_seed(2)
    source, target = torch.randn(5, 6, 7, generator=g), torch.randn(5, 8, 9, generator=g)
    got = patch_distance_image(source, (2, 3), target, radius=0)
    assert torch.allclose(got, squared_distance_image(source[:, 3, 2], target), atol=1e-4)


def test_patch_match_finds_a_shifted_copy():
    g = torch.Generator().manual_seed(3)
    source = torch.randn(4, 10, 12, generator=g)
    target = torch.roll(source, shifts=(2, 3), dims=(1, 2))
    assert patch_match(source, (5, 4), target, radius=1)[0] == (8, 6)
