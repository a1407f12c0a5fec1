"""The graph diagnostics by hand, on a 4-node graph whose figures are known exactly."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cadon_viz.graph.diagnostics import (
    class_purity,
    edge_precision,
    graph_diagnostics,
    landing_shares,
    negative_rows,
    perplexity,
)
from cadon_viz.graph.similarity import GraphConfig, build_similarity_graph
from cadon_viz.graph.walks import GraphWalker

CODES = np.array([0, 0, 1, 1])


def test_edge_precision_and_landing_shares_by_hand():
    W = np.array([[0, 3, 1, 0], [3, 0, 0, 0], [1, 0, 0, 2], [0, 0, 2, 0]], dtype=float)
    # same-category weight: 3 (0-1) + 2 (2-3), across: 1 (0-2), each pair counted twice
    assert edge_precision(W, CODES) == pytest.approx(5 / 6)
    assert edge_precision(np.zeros((4, 4)), CODES) is None
    rows = np.array([[0.5, 0.5, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0.25, 0.25, 0.25, 0.25]])
    shares = landing_shares(rows, CODES)
    assert shares["same_sequence"] == pytest.approx((0.5 + 0 + 0 + 0.25) / 4)
    assert shares["same_category"] == pytest.approx((0.5 + 0 + 1 + 0.25) / 4)
    assert shares["other_category"] == pytest.approx((0 + 1 + 0 + 0.5) / 4)
    assert class_purity(np.array([0, 0, 0, 1]), CODES) == pytest.approx(3 / 4)
    assert perplexity(np.array([[0.5, 0.5, 0, 0], [1, 0, 0, 0]])) == pytest.approx(1.5)


def test_negative_rows_redraw_the_anchor_like_the_sampler():
    W = np.array([[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]], dtype=float)
    C = np.array([[0, 0.1, 1, 1], [0.1, 0, 1, 1], [1, 1, 0, 0.1], [1, 1, 0.1, 0]])
    walker = GraphWalker.from_weights(W, C, p=0.5, length=2, negative_power=1.0)
    rows = negative_rows(walker)
    rng = np.random.default_rng(0)
    for anchor in range(4):
        drawn = []
        while len(drawn) < 20_000:
            nodes, _, _ = walker.sample_many(np.full(5_000, anchor), rng)
            drawn.extend(nodes[nodes != anchor].tolist())  # the sampler redraws the anchor
        freq = np.bincount(drawn[:20_000], minlength=4) / 20_000
        np.testing.assert_allclose(freq, rows[anchor], atol=0.015)


def test_two_clean_blobs_give_perfect_figures():
    rng = np.random.default_rng(0)
    seq = np.repeat(np.arange(4), 6)
    feats = np.array([[0.0, 0.0], [5.0, 5.0]])[seq // 2] + 0.1 * rng.standard_normal((24, 2))
    graph = build_similarity_graph(feats.astype(np.float32), seq, labels=["a", "a", "b", "b"],
                                   config=GraphConfig(n_global=2))
    graph = dataclasses.replace(graph, classes=np.array([0, 0, 1, 1]))
    d = graph_diagnostics(graph)
    assert d["edge_precision"] == 1.0 and d["positive_other_category"] == 0.0
    assert d["negative_other_category"] == pytest.approx(1.0)
    assert d["class_purity"] == 1.0 and d["classes_found"] == 2
    assert "edge_precision" not in graph_diagnostics(graph, labels=[None] * 4)
