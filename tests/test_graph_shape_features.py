"""The shape-colour featuriser: its pure summaries by hand, and the featuriser on spheres."""

from __future__ import annotations

import numpy as np
import pytest

from cadon_viz.data import Dataset
from cadon_viz.graph.features import FeaturiserError, featurise_sequences, make_featuriser
from cadon_viz.graph.shape_features import (
    ShapeColourConfig,
    ShapeColourFeaturiser,
    ShapeProportionColourFeaturiser,
    block_weights,
    colour_histogram,
    extent,
    object_points,
    proportions,
    voxel_downsample,
)
from cadon_viz.testing import write_sphere_scene


def test_object_points_back_project_the_eroded_mask():
    K = np.array([[100.0, 0, 10], [0, 100.0, 8], [0, 0, 1]])
    depth = np.full((16, 20), 2.0, np.float32)
    depth[0, 0] = 0.0  # no reading
    mask = np.zeros((16, 20), bool)
    mask[4:12, 5:15] = True
    points = object_points(depth, mask, K, erode=1)
    assert len(points) == 6 * 8  # one pixel off every side of the 8 x 10 box
    np.testing.assert_allclose(points[:, 2], 2.0)
    v, u = 5, 6  # the first kept pixel, row-major
    np.testing.assert_allclose(points[0], [(u - 10) * 2 / 100, (v - 8) * 2 / 100, 2.0])
    assert len(object_points(depth, mask, K, erode=0)) == 80
    assert object_points(depth, np.zeros_like(mask), K).shape == (0, 3)


def test_voxel_downsample_averages_each_voxel():
    points = np.array([[0.001, 0.001, 0.001], [0.003, 0.003, 0.003], [0.05, 0, 0]])
    out = voxel_downsample(points, 0.004)
    assert len(out) == 2
    np.testing.assert_allclose(sorted(out[:, 0]), [0.002, 0.05])


def test_extent_of_a_segment_and_of_too_few_points():
    x = np.linspace(0.0, 0.3, 301)
    line = np.stack([x, np.zeros_like(x), np.zeros_like(x)], 1)
    e = extent(line)
    assert e[0] == pytest.approx(100 * 0.3 / np.sqrt(12), rel=0.01)  # uniform on 30 cm
    np.testing.assert_allclose(e[1:], 0.0, atol=1e-6)
    assert extent(line[:2]).tolist() == [0.0, 0.0, 0.0]


def test_colour_histogram_bins_hue_saturation_and_grey():
    rgb = np.zeros((4, 4, 3), np.uint8)
    rgb[:2] = (255, 0, 0)  # saturated red: hue bin 0, top saturation bin
    rgb[2:] = (128, 128, 128)  # grey: a value bin
    mask = np.ones((4, 4), bool)
    h = colour_histogram(rgb, mask, hue_bins=4, saturation_bins=2, grey_bins=2)
    assert h.shape == (4 * 2 + 2,)
    assert np.sum(h**2) == pytest.approx(1.0)  # square roots of a distribution
    assert h[1] == pytest.approx(np.sqrt(0.5)) and h[8 + 1] == pytest.approx(np.sqrt(0.5))
    assert colour_histogram(rgb, np.zeros_like(mask)).sum() == 0


@pytest.fixture(scope="module")
def spheres(tmp_path_factory):
    root = tmp_path_factory.mktemp("shape_colour")
    for name, radius, tint in [("small_red", 0.05, (1, 0.2, 0.2)), ("big_red", 0.12, (1, 0.2, 0.2)),
                               ("small_blue", 0.05, (0.2, 0.3, 1))]:
        write_sphere_scene(root / name, n_frames=5, width=64, height=48, radius=radius,
                           tint=tint, object_name=name, category=name.split("_")[1])
    return Dataset.open(root)


def test_featuriser_is_standardised_deterministic_and_tells_size_and_colour(spheres):
    scenes = spheres.training_sequences()
    a = featurise_sequences(scenes, make_featuriser("shape-colour"))
    b = featurise_sequences(scenes, make_featuriser("shape-colour"))
    np.testing.assert_array_equal(a.features, b.features)
    assert a.features.shape == (15, ShapeColourFeaturiser().dim)
    np.testing.assert_allclose(a.features.mean(0), 0.0, atol=1e-5)  # fitted on these frames
    by = {name: a.features[a.sequence == i] for i, name in enumerate(a.names)}

    def gap(x, y, block):
        return np.linalg.norm(by[x][:, block].mean(0) - by[y][:, block].mean(0))

    size, colour = slice(0, 3), slice(3, None)
    assert gap("small_red", "big_red", size) > 3 * gap("small_red", "small_blue", size)
    assert gap("small_red", "small_blue", colour) > 1.5 * gap("small_red", "big_red", colour)


def test_featuriser_needs_fit_and_frames(spheres):
    feat = make_featuriser("shape-colour")
    frames = list(spheres.training_sequences()[0].frames)
    with pytest.raises(FeaturiserError, match="before fit"):
        feat.featurise_frames(frames)
    with pytest.raises(FeaturiserError, match="depth"):
        feat([f.rgb() for f in frames], [f.mask() for f in frames])
    with pytest.raises(FeaturiserError, match="at least one frame"):
        feat.fit([])


def test_frames_seen_by_fit_are_summarised_once(spheres, monkeypatch):
    import cadon_viz.graph.shape_features as sf

    calls = []
    real = sf.frame_summary
    monkeypatch.setattr(sf, "frame_summary", lambda *a, **k: calls.append(1) or real(*a, **k))
    scenes = spheres.training_sequences()
    featurise_sequences(scenes, make_featuriser("shape-colour"))
    assert len(calls) == sum(len(s.frames) for s in scenes)  # fit read them; reuse after


def test_proportions_do_not_change_with_size():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(400, 3)) * [0.05, 0.03, 0.01]
    small, large = extent(points), extent(2.5 * points)
    np.testing.assert_allclose(large, 2.5 * small)
    np.testing.assert_allclose(proportions(large), proportions(small))
    np.testing.assert_allclose(proportions(small), small[1:] / small[0])
    assert proportions(np.zeros(3)).tolist() == [0.0, 0.0]


def test_proportion_block_is_weighted_and_absent_at_weight_zero():
    plain = block_weights(ShapeColourConfig())
    assert len(plain) == 3 + 16 * 2 + 4  # shape-colour as before: extent, colour
    weighted = block_weights(ShapeColourConfig(proportion_weight=2.0))
    assert len(weighted) == len(plain) + 2
    np.testing.assert_allclose(weighted[3:5], 2.0 / np.sqrt(2))
    np.testing.assert_allclose(weighted[:3], plain[:3])
    np.testing.assert_allclose(weighted[5:], plain[3:])
    with pytest.raises(ValueError, match="weights must be >= 0"):
        ShapeColourConfig(proportion_weight=-1.0)


def test_shape_proportion_colour_sets_two_sizes_of_one_shape_together(spheres):
    scenes = spheres.training_sequences()
    feat = make_featuriser("shape-proportion-colour")
    out = featurise_sequences(scenes, feat)
    assert out.features.shape == (15, ShapeColourFeaturiser().dim + 2)
    raw = {s.meta.objects[0].object: feat.summaries(list(s.frames)).mean(0) for s in scenes}
    small, big = raw["small_red"], raw["big_red"]
    assert big[0] > 2 * small[0]  # extents in cm differ with the radius (0.05 against 0.12 m)
    # the proportions stay within 30% (the eroded rim of the small sphere at 64 x 48 px
    # flattens its visible cap a little), where the extents differ 2.4 times
    np.testing.assert_allclose(small[3:5], big[3:5], rtol=0.3)
    with pytest.raises(FeaturiserError, match="positive proportion weight"):
        ShapeProportionColourFeaturiser(ShapeColourConfig())
