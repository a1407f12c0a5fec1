"""Random walks: transition matrices, and empirical frequencies against the exact ones."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chisquare

from cadon_viz.graph.walks import (
    GraphWalker,
    complement_matrix,
    dissimilar_matrix,
    transition_matrix,
)

# node 3 has no edge at all; node 4 only a weak one to node 0
W = np.array(
    [
        [0, 2, 1, 0, 0.5],
        [2, 0, 3, 0, 0],
        [1, 3, 0, 0, 0],
        [0, 0, 0, 0, 0],
        [0.5, 0, 0, 0, 0],
    ],
    dtype=float,
)
C = np.array(
    [
        [0, 0.1, 0.2, 1.0, 0.5],
        [0.1, 0, 0.0, 0.8, 0.6],
        [0.2, 0.0, 0, 0.7, 0.9],
        [1.0, 0.8, 0.7, 0, 0.3],
        [0.5, 0.6, 0.9, 0.3, 0],
    ]
)


def test_transition_matrix_rows():
    P = transition_matrix(W)
    np.testing.assert_allclose(P.sum(1), 1)
    np.testing.assert_allclose(P[0], [0, 2 / 3.5, 1 / 3.5, 0, 0.5 / 3.5])
    assert P[3].tolist() == [0, 0, 0, 1, 0]  # no edge: the walk stays in its own sequence
    uniform = transition_matrix(W, zero_rows="uniform")
    np.testing.assert_allclose(uniform[3], [0.25, 0.25, 0.25, 0, 0.25])
    assert transition_matrix(np.zeros((1, 1))).tolist() == [[1.0]]
    diag = transition_matrix(W + np.eye(5))  # self weights are ignored
    np.testing.assert_allclose(diag, transition_matrix(W))
    with pytest.raises(ValueError, match="non-negative"):
        transition_matrix(-W)
    Q = dissimilar_matrix(C)
    np.testing.assert_allclose(Q[1], [0.1 / 1.5, 0, 0, 0.8 / 1.5, 0.6 / 1.5])
    assert (np.diag(Q) == 0).all()
    Q2 = dissimilar_matrix(C, power=2.0)
    np.testing.assert_allclose(Q2[1], np.array([0.01, 0, 0, 0.64, 0.36]) / 1.01)
    with pytest.raises(ValueError, match="power"):
        dissimilar_matrix(C, power=0.0)


def test_complement_matrix_is_one_minus_the_walk_without_the_anchor():
    P = transition_matrix(W)
    Q = complement_matrix(P)
    expected = 1.0 - P
    np.fill_diagonal(expected, 0.0)
    np.testing.assert_allclose(Q, expected / expected.sum(1, keepdims=True))
    assert (np.diag(Q) == 0).all()


@pytest.mark.parametrize("p,length,negatives", [
    (1.0, 1, "confidence"), (0.0, 1, "confidence"), (0.6, 3, "confidence"),
    (0.0, 1, "complement"), (0.3, 3, "complement"),
])
def test_walker_frequencies_follow_its_distribution(p, length, negatives):
    walker = GraphWalker.from_weights(W, C, p=p, length=length, negatives=negatives)
    rng = np.random.default_rng(0)
    m = 40_000
    for anchor in range(5):
        nodes, conf, similar = walker.sample_many(np.full(m, anchor), rng)
        expected = walker.distribution(anchor) * m
        counts = np.bincount(nodes, minlength=5)
        assert counts[expected == 0].sum() == 0  # impossible nodes never come out
        keep = expected > 0
        if keep.sum() == 1:  # a single possible node: every draw is it
            assert counts[keep].item() == m
        else:
            assert chisquare(counts[keep], expected[keep]).pvalue > 1e-3
        # the loss weight: c for walked nodes and complement draws, 1 for confidence draws
        expected_weight = np.where(similar | (negatives == "complement"), C[anchor, nodes], 1.0)
        np.testing.assert_array_equal(conf, expected_weight)
        assert abs(similar.mean() - p) < 0.02


def test_complement_draw_frequencies_follow_one_minus_p():
    walker = GraphWalker.from_weights(W, C, p=0.0, length=1, negatives="complement")
    rng = np.random.default_rng(5)
    m = 40_000
    for anchor in range(5):
        nodes = walker.dissimilar_many(np.full(m, anchor), rng)
        assert (nodes != anchor).all()  # never the anchor's own sequence
        target = 1.0 - walker.transition[anchor]
        target[anchor] = 0.0
        counts = np.bincount(nodes, minlength=5)
        keep = target > 0
        assert chisquare(counts[keep], (target / target.sum() * m)[keep]).pvalue > 1e-3


def test_one_step_frequencies_equal_the_transition_matrix():
    walker = GraphWalker.from_weights(W, C, p=1.0)
    rng = np.random.default_rng(1)
    anchors = np.repeat(np.arange(5), 20_000)
    nodes = walker.similar_many(anchors, rng)
    freq = np.stack([np.bincount(nodes[anchors == a], minlength=5) / 20_000 for a in range(5)])
    np.testing.assert_allclose(freq, walker.transition, atol=0.015)
    np.testing.assert_allclose(walker.walk_matrix(), walker.transition)


def test_dissimilar_never_returns_anchor_or_zero_confidence_nodes():
    walker = GraphWalker.from_weights(W, C)
    rng = np.random.default_rng(2)
    anchors = rng.integers(0, 5, 10_000)
    nodes = walker.dissimilar_many(anchors, rng)
    assert (nodes != anchors).all()
    assert (C[anchors, nodes] > 0).all()


def test_walker_is_deterministic_for_a_seed():
    walker = GraphWalker.from_weights(W, C, p=0.5, length=2)
    a = [walker.sample(i % 5, np.random.default_rng(7)) for i in range(20)]
    b = [walker.sample(i % 5, np.random.default_rng(7)) for i in range(20)]
    assert a == b
    s = a[0]
    assert s.confidence == (C[0, s.node] if s.similar else 1.0) and isinstance(s.similar, bool)
    with pytest.raises(ValueError, match="p must"):
        GraphWalker.from_weights(W, C, p=1.5)
    with pytest.raises(ValueError, match="length"):
        GraphWalker.from_weights(W, C, length=0)
