"""Noise of the correspondence figures: bootstrap intervals, paired differences, seeds."""

from __future__ import annotations

import numpy as np
import pytest

from cadon_viz.data.keypoints import Category, ImageRecord, Instance, Keypoint, KeypointFile
from cadon_viz.eval.intervals import (
    bootstrap_intervals,
    paired_differences,
    paired_table,
    seed_spread,
    seed_t_interval,
)
from cadon_viz.eval.pairs import evaluation_pairs, same_instance


def test_bootstrap_interval_holds_the_estimate_and_shrinks_with_pairs():
    rng = np.random.default_rng(0)
    few, many = rng.uniform(0, 0.2, 50), rng.uniform(0, 0.2, 5000)
    a, b = bootstrap_intervals(few), bootstrap_intervals(many)
    for key, value in (("under_0.05", (few <= 0.05).mean()), ("median", np.median(few))):
        assert a[key][0] <= value <= a[key][1]
    width = {k: (v[1] - v[0]) for k, v in a.items()}
    assert all(b[k][1] - b[k][0] < width[k] / 3 for k in a)  # ~ 1 / sqrt(n)
    assert bootstrap_intervals(few, seed=3) == bootstrap_intervals(few, seed=3)
    assert np.isnan(bootstrap_intervals(np.zeros(0))["median"][0])


def test_paired_difference_sees_a_shift_that_unpaired_intervals_hide():
    rng = np.random.default_rng(1)
    base = rng.uniform(0, 0.2, 400)  # pair difficulty varies a lot ...
    better = np.clip(base - 0.01, 0, None)  # ... a method better on every pair by 0.01
    d = paired_differences(base, better)["auc_0.10"]
    assert d["difference"] > 0 and d["low"] > 0  # the paired interval excludes 0
    ia, ib = bootstrap_intervals(base)["auc_0.10"], bootstrap_intervals(better)["auc_0.10"]
    assert ib[0] < ia[1]  # the two separate intervals overlap
    same = paired_differences(base, base)["under_0.05"]
    assert same == {"difference": 0.0, "low": 0.0, "high": 0.0}
    with pytest.raises(ValueError, match="same pairs"):
        paired_differences(base, base[:-1])
    table = paired_table({"don": base, "don-soft": better}, "don")
    assert list(table) == ["don-soft - don"]
    assert paired_table({"x": base}, "don") == {}


def test_seed_spread():
    s = seed_spread([0.1, 0.2, 0.3])
    assert s["mean"] == pytest.approx(0.2) and s["std"] == pytest.approx(0.1)
    assert (s["min"], s["max"], s["runs"]) == (0.1, 0.3, 3)
    assert seed_spread([0.5])["std"] == 0.0


def test_same_instance_tells_own_instance_from_another_of_its_category():
    images = tuple(ImageRecord(i, f"s{i}", 0, f"{i}.png", 10, 10) for i in range(3))
    instances = (Instance(0, 0, 0, 1, "can_1"), Instance(1, 1, 0, 1, "can_1"),
                 Instance(2, 2, 0, 1, "can_2"))
    keypoints = tuple(Keypoint(i, "top", 5.0, 5.0) for i in range(3))
    content = KeypointFile((Category(0, "can", ("top",)),), images, instances, keypoints)
    pairs = evaluation_pairs(content, "single_object")
    mask = same_instance(content, pairs)
    for pair, same in zip(pairs, mask, strict=True):
        objects = {pair.query_image, pair.target_image}
        assert same == (objects == {0, 1})
    assert mask.any() and not mask.all()


def test_cluster_bootstrap_resamples_whole_query_keypoints():
    rng = np.random.default_rng(4)
    base = rng.uniform(0, 0.2, 60)
    copies = np.repeat(base, 10)  # every query keypoint matched into 10 targets alike
    clusters = np.repeat(np.arange(60), 10)
    naive = bootstrap_intervals(copies)["under_0.05"]
    cluster = bootstrap_intervals(copies, clusters=clusters)["under_0.05"]
    single = bootstrap_intervals(base)["under_0.05"]
    assert (cluster[1] - cluster[0]) > 2 * (naive[1] - naive[0])  # pairs are not independent
    assert cluster == pytest.approx(single, abs=0.03)  # as wide as the 60 queries allow
    d = paired_differences(copies, copies * 0.5, clusters=clusters)["median"]
    assert d["difference"] == pytest.approx(-0.5 * np.median(copies))
    assert d["low"] <= d["difference"] <= d["high"]


def test_seed_t_interval_by_hand():
    low, high = seed_t_interval([0.1, 0.2, 0.3])
    half = 4.302652729911275 * 0.1 / np.sqrt(3)  # t(0.975, 2 degrees of freedom)
    assert low == pytest.approx(0.2 - half) and high == pytest.approx(0.2 + half)
    assert seed_t_interval([0.5]) is None
