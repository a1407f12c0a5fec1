"""The object context search against brute force and hand-made descriptor images."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from cadon_viz.model.context import (
    ObjectContext,
    clicked_object,
    context_image,
    context_match,
    likeness_image,
    object_descriptors,
    target_context,
)
from cadon_viz.model.query import best_match, squared_distance_image


def test_likeness_is_the_squared_distance_to_the_nearest_object_descriptor():
    g = torch.Generator().manual_seed(0)
    target, objects = torch.randn(5, 6, 7, generator=g), torch.randn(9, 5, generator=g)
    brute = torch.stack([squared_distance_image(o, target) for o in objects]).min(0).values
    got = likeness_image(target, objects, chunk=10)  # chunks that do not divide 42 pixels
    np.testing.assert_allclose(got, brute.numpy(), rtol=1e-4, atol=1e-4)
    assert got.min() >= 0


def test_object_descriptors_sample_the_mask_only_and_follow_the_seed():
    image = torch.arange(2 * 4 * 5, dtype=torch.float32).reshape(2, 4, 5)
    mask = np.zeros((4, 5), bool)
    mask[1:3, 1:4] = True
    inside = {tuple(image[:, v, u].tolist()) for v, u in zip(*np.nonzero(mask), strict=True)}
    got = object_descriptors(image, mask, samples=4, seed=3)
    assert got.shape == (4, 2) and {tuple(r) for r in got.tolist()} <= inside
    assert torch.equal(got, object_descriptors(image, mask, samples=4, seed=3))
    assert object_descriptors(image, mask, samples=100).shape == (6, 2)  # all of them
    with pytest.raises(ValueError, match="selects no pixel"):
        object_descriptors(image, np.zeros((4, 5), bool), 4)
    with pytest.raises(ValueError, match="does not match"):
        object_descriptors(image, np.ones((3, 5), bool), 4)


def test_clicked_object_samples_above_the_table_or_everything_without_one():
    image = torch.arange(2 * 4 * 5, dtype=torch.float32).reshape(2, 4, 5)
    settings = ObjectContext(samples=3, seed=2)
    above = np.zeros((4, 5), bool)
    above[0, :2] = True  # two pixels: both are taken
    got = clicked_object(image, above, settings)
    assert {tuple(r) for r in got.tolist()} == {tuple(image[:, 0, u].tolist()) for u in (0, 1)}
    none = clicked_object(image, np.zeros((4, 5), bool), settings)  # no table: any pixel
    assert torch.equal(none, object_descriptors(image, np.ones((4, 5), bool), 3, seed=2))


def test_target_context_uses_the_settings_window():
    g = torch.Generator().manual_seed(4)
    target, objects = torch.randn(3, 30, 40, generator=g), torch.randn(5, 3, generator=g)
    settings = ObjectContext(radius=0.1)  # 5 px on a 50 px diagonal
    want = context_image(likeness_image(target, objects), 5)
    np.testing.assert_allclose(target_context(target, objects, settings), want, rtol=1e-6)
    narrow = target_context(target, objects, ObjectContext(radius=0.02))
    assert not np.allclose(narrow, want)


def test_weight_zero_is_the_plain_best_match():
    g = torch.Generator().manual_seed(1)
    target, query = torch.randn(4, 9, 11, generator=g), torch.randn(4, generator=g)
    squared = squared_distance_image(query, target).numpy()
    context = np.random.default_rng(0).random((9, 11)).astype(np.float32)
    assert context_match(squared, context, 0.0) == best_match(query, target)[0]


def _two_objects():
    """A 1-D descriptor scene: the clicked kind of object (value 0) at columns 2-9, another
    object (value 5) at columns 14-21 with one pixel that resembles the query best."""
    target = torch.full((1, 1, 24), 10.0)
    target[0, 0, 2:10] = torch.linspace(0.0, 0.7, 8)
    target[0, 0, 14:22] = 5.0
    target[0, 0, 17] = 0.33  # the look-alike pixel on the wrong object
    objects = torch.linspace(0.0, 0.7, 8)[:, None]  # the clicked object's descriptors
    return target, objects


def test_the_context_moves_a_match_off_a_lone_look_alike_onto_the_clicked_kind():
    target, objects = _two_objects()
    query = torch.tensor([0.33])  # nearest on the clicked object: column 5 (0.3)
    squared = squared_distance_image(query, target).numpy()
    assert best_match(query, target)[0] == (17, 0)  # the plain match: the wrong object
    context = context_image(likeness_image(target, objects), 2)
    assert context_match(squared, context, 2.0) == (5, 0)  # the clicked kind, its pixel


def test_a_region_limits_the_search():
    target, objects = _two_objects()
    squared = squared_distance_image(torch.tensor([0.33]), target).numpy()
    context = context_image(likeness_image(target, objects), 2)
    region = np.zeros((1, 24), bool)
    region[0, 14:22] = True
    assert context_match(squared, context, 2.0, region) == (17, 0)
    assert context_match(squared, context, 2.0, np.zeros((1, 24), bool)) is None


def test_context_image_is_a_window_mean():
    like = np.zeros((5, 5), np.float32)
    like[2, 2] = 9.0
    got = context_image(like, 1)
    assert got[2, 2] == pytest.approx(1.0) and got[0, 0] == 0.0


def test_settings_are_checked():
    assert ObjectContext().radius_px(240, 320) == 7  # 0.0175 of a 400 px diagonal
    assert ObjectContext(radius=0.0375).radius_px(240, 320) == 15
    assert ObjectContext(radius=0.001).radius_px(12, 16) == 1
    for bad in ({"weight": -1.0}, {"weight": float("nan")}, {"radius": 0.0},
                {"radius": 0.9}, {"samples": 0}):
        with pytest.raises(ValueError, match="object context"):
            ObjectContext(**bad)
