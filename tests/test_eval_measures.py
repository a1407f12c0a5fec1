"""DON's measures (false positives, true-match distance, 3D error) on known-answer models."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from test_eval_correspondence import ColourIsNormal, Constant, benchmark  # noqa: F401

from cadon_viz.eval.correspondence import MethodResult, evaluate
from cadon_viz.eval.intervals import kind_metrics, paired_table
from cadon_viz.eval.measure_stats import (
    MEASURES,
    add_measures,
    measure_summary,
    paired_measure,
    plot_measure_cdfs,
)
from cadon_viz.eval.measures import (
    answer_pixels,
    false_positive_fraction,
    pair_measures,
    true_match_distance,
)
from cadon_viz.eval.report import build_report
from cadon_viz.model.query import squared_distance_image

H, W = 12, 16


def position_image() -> torch.Tensor:
    """A position model: each pixel's descriptor is its own (u, v) coordinate."""
    v, u = torch.meshgrid(torch.arange(H, dtype=torch.float32),
                          torch.arange(W, dtype=torch.float32), indexing="ij")
    return torch.stack([u, v])


def test_position_model_has_no_false_positives_and_zero_distance():
    target = position_image()
    for u, v in ((0, 0), (7, 5), (15, 11)):
        m = pair_measures(target[:, v, u], target, np.array([[u, v]], float))
        assert m.false_positives == 0.0 and m.true_distance == 0.0
        assert np.isnan(m.false_positives_masked)  # no mask given


def test_constant_model_has_every_other_pixel_as_a_false_positive():
    target = torch.zeros(3, H, W)
    region = torch.zeros(H, W, dtype=torch.bool)
    region[2:6, 3:8] = True  # 20 object pixels, the answer among them
    m = pair_measures(torch.zeros(3), target, np.array([[4.0, 3.0]]), region)
    assert m.false_positives == pytest.approx((H * W - 1) / (H * W))
    assert m.false_positives_masked == pytest.approx(19 / 20)
    assert m.true_distance == 0.0


def test_a_shifted_query_counts_the_pixels_nearer_than_the_truth():
    target = position_image()
    query = torch.tensor([5.0, 5.0])  # the truth (7, 5) lies 2 away
    squared = squared_distance_image(query, target)
    answers = answer_pixels(np.array([[7.0, 5.0]]), H, W)
    assert true_match_distance(squared, answers) == pytest.approx(2.0)
    closer = int((squared <= 4.0).sum()) - 1  # the disc of radius 2, less the truth itself
    assert false_positive_fraction(squared, answers) == pytest.approx(closer / (H * W))
    assert np.isnan(false_positive_fraction(squared, answers, torch.zeros(H, W, dtype=bool)))


def test_the_nearest_of_several_answers_is_the_true_match_and_no_answer_is_false():
    target = position_image()
    query = target[:, 4, 4]
    answers = answer_pixels(np.array([[10.0, 4.0], [5.0, 4.0]]), H, W)
    squared = squared_distance_image(query, target)
    assert true_match_distance(squared, answers) == pytest.approx(1.0)
    # (4, 4) itself and its 3 other neighbours at distance 1 are false positives
    assert false_positive_fraction(squared, answers) == pytest.approx(4 / (H * W))


def test_answer_pixels_round_and_stay_inside_the_image():
    uv = answer_pixels(np.array([[-0.4, 11.4], [15.6, 2.5]]), H, W)
    assert uv.tolist() == [[0, 11], [15, 2]]


def test_summary_intervals_hold_the_estimate_and_skip_undefined_pairs():
    rng = np.random.default_rng(0)
    values = np.concatenate([rng.uniform(0, 1, 200), [np.nan] * 5])
    s = measure_summary(values, clusters=np.arange(205) // 4)
    assert s["pairs"] == 200
    for stat in ("mean", "median"):
        assert s["ci95"][stat][0] <= s[stat] <= s["ci95"][stat][1]
    assert measure_summary(np.full(3, np.nan))["pairs"] == 0


def test_paired_measure_is_zero_for_the_same_values_and_signed_for_a_shift():
    rng = np.random.default_rng(1)
    a = rng.uniform(0, 1, 300)
    same = paired_measure(a, a.copy())
    assert same["mean"] == {"difference": 0.0, "low": 0.0, "high": 0.0}
    worse = paired_measure(a, a + 0.1 + rng.normal(0, 0.01, 300))
    assert worse["mean"]["difference"] == pytest.approx(0.1, abs=0.01)
    assert worse["mean"]["low"] > 0.05 and worse["median"]["low"] > 0.05
    with pytest.raises(ValueError):
        paired_measure(a, a[:10])


def test_exact_model_scores_no_false_positives_and_constant_model_all(benchmark, tmp_path):  # noqa: F811
    dataset, content = benchmark
    results = {}
    for kind in ("single_object", "multi_object"):
        res = evaluate(dataset, content, {"exact": ColourIsNormal(), "constant": Constant()},
                       kind, progress=False)
        exact, constant = res["exact"], res["constant"]
        assert exact.false_positives.size == exact.errors.size == 18
        assert exact.false_positives.max() < 0.005 and exact.true_distances.max() < 0.05
        assert np.nanmax(exact.false_positives_masked) < 0.05  # the sphere's mask
        assert np.nanmax(exact.errors_3d) * 100 < 1.0  # cm
        assert constant.false_positives.min() > 0.99
        assert constant.false_positives_masked.min() > 0.95
        assert np.all(constant.true_distances == 0.0)
        results[kind] = res
    res, clusters = results["multi_object"], np.arange(18) // 3
    errors = {n: r.errors for n, r in res.items()}
    metrics = kind_metrics(errors, {n: r.metrics() for n, r in res.items()}, 0, clusters)
    before = {n: dict(m) for n, m in metrics.items()}
    paired = paired_table(errors, "exact", clusters=clusters)
    add_measures(metrics, paired, res, "exact", clusters=clusters)
    for name in metrics:
        assert {k: metrics[name][k] for k in before[name]} == before[name]  # nothing changed
        assert set(MEASURES) <= set(metrics[name])
    assert metrics["exact"]["error_3d_cm"]["median"] < 1.0
    assert metrics["constant"]["false_positives"]["mean"] > 0.99
    fp = paired["constant - exact"]["false_positives_mean"]
    assert fp["low"] > 0.9 and fp["difference"] > 0.9
    figures = plot_measure_cdfs(results, tmp_path)
    assert {p.name for p in figures} == {f"cdf_{k}.png" for k in MEASURES}
    assert all(p.stat().st_size > 10_000 for p in figures)
    # the report shows the figures, a table of the measures and their paired differences
    (tmp_path / "cdf.png").write_bytes(b"\x89PNG")
    (tmp_path / "metrics.json").write_text(json.dumps(
        {"multi_object": metrics, "paired": {"multi_object": paired}}))
    text = build_report(tmp_path, tmp_path / "out" / "report.md").read_text()
    assert "**DON's measures, multi-object targets**" in text
    assert "![results_cdf_false_positives.png](results_cdf_false_positives.png)" in text
    assert (tmp_path / "out" / "results_cdf_error_3d_cm.png").is_file()
    measures_part = text.split("**DON's measures, paired differences, multi-object")[1]
    row = next(line for line in measures_part.splitlines()
               if line.startswith("| constant - exact |"))
    assert row.count("[") == 5


def test_a_result_without_measures_still_reports_its_errors():
    r = MethodResult(np.array([0.01, 0.2]), np.array([0.001, np.nan]))
    assert r.metrics()["pairs"] == 2 and r.false_positives.size == 0
