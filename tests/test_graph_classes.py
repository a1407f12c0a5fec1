"""Classes: Hungarian accuracy, discovery without K, and the DON+Hard projection net."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from cadon_viz.graph.classes import (
    ProjectionNet,
    agreement,
    discover_classes,
    hungarian_accuracy,
    kmeans_classes,
    train_projection,
    triplet_loss,
)
from cadon_viz.graph.similarity import GraphConfig, build_similarity_graph


def planted(n_classes=4, per_class=8, frames=12, dim=64, seed=1):
    """Frames around a few Gaussian class centres, with a per-sequence offset."""
    rng = np.random.default_rng(seed)
    cls = np.repeat(np.arange(n_classes), per_class)
    centres = rng.normal(size=(n_classes, dim))
    feats = np.concatenate([
        centres[c] + 0.1 * rng.normal(size=dim) + 0.2 * rng.normal(size=(frames, dim))
        for c in cls
    ]).astype(np.float32)
    return feats, np.repeat(np.arange(len(cls)), frames), [f"class{c}" for c in cls]


@pytest.fixture(scope="module")
def graph():
    feats, seq, labels = planted()
    g = build_similarity_graph(feats, seq, labels=labels, config=GraphConfig(n_global=6))
    return feats, g


def test_hungarian_accuracy():
    assert hungarian_accuracy([2, 2, 0, 0, 1], ["a", "a", "b", "b", "c"]) == 1.0
    assert hungarian_accuracy([0, 0, 1, 1, 2], ["a", "a", "b", "b", "b"]) == pytest.approx(0.8)
    assert hungarian_accuracy([0, 0, 0, 0], ["a", "a", "b", "b"]) == 0.5
    assert hungarian_accuracy([0, 1, 2, 3], ["a", "a", "a", "a"]) == 0.25
    assert hungarian_accuracy([], []) == 1.0
    with pytest.raises(ValueError, match="predictions"):
        hungarian_accuracy([0], [0, 1])


def test_agreement_skips_unknown_truth():
    a = agreement([0, 0, 1, 1, 5], ["x", "x", "y", "y", None])
    assert (a.n_items, a.n_pred, a.n_true) == (4, 2, 2)
    assert a.ari == pytest.approx(1) and a.nmi == pytest.approx(1) and a.accuracy == 1
    assert "2 classes found for 2 true" in str(a)
    assert np.isnan(agreement([0], [None]).ari)


@pytest.mark.parametrize("method", ["louvain", "greedy", "hdbscan"])
def test_discovery_recovers_planted_classes(graph, method):
    _, g = graph
    found = discover_classes(g.W, g.W_minus, method=method, seed=0)
    score = agreement(found.labels, g.labels)
    assert found.n_classes == 4 and score.accuracy == 1.0 and score.ari == pytest.approx(1.0)
    again = discover_classes(g.W, g.W_minus, method=method, seed=0)
    np.testing.assert_array_equal(found.labels, again.labels)


def test_discovery_edge_cases():
    empty = discover_classes(np.zeros((3, 3)), method="louvain")
    assert empty.n_classes == 3  # no edges: every node alone
    assert discover_classes(np.zeros((1, 1)), np.zeros((1, 1)), method="hdbscan").n_classes == 1
    with pytest.raises(ValueError, match="needs W_minus"):
        discover_classes(np.zeros((3, 3)), method="hdbscan")


def test_kmeans_classes_recovers_planted_blobs():
    rng = np.random.default_rng(0)
    truth = np.repeat(np.arange(3), 10)
    x = np.array([[0, 0], [5, 5], [-5, 5]])[truth] + rng.normal(size=(30, 2)) * 0.2
    labels = kmeans_classes(x, 3, seed=0)
    assert hungarian_accuracy(labels, truth) == 1.0 and labels[0] in (0, 1, 2)


def test_triplet_loss_by_hand():
    a, p, n = torch.tensor([[0.0, 0]]), torch.tensor([[1.0, 0]]), torch.tensor([[0.0, 2]])
    assert triplet_loss(a, p, n, 0.5, margin=2.0).item() == pytest.approx(0.0)  # 1 - 2 + 1
    assert triplet_loss(a, p, n, 1.0, margin=2.0).item() == pytest.approx(1.0)  # 1 - 2 + 2
    assert triplet_loss(a, p, n, 0.0, margin=2.0).item() == 0.0  # c = 0: no push
    batch = triplet_loss(a.repeat(2, 1), p.repeat(2, 1), n.repeat(2, 1),
                         torch.tensor([1.0, 2.0]), margin=2.0, reduction="none")
    assert batch.tolist() == pytest.approx([1.0, 3.0])
    x = a.clone().requires_grad_(True)
    triplet_loss(x, p, n, 1.0, margin=2.0).backward()
    assert x.grad is not None and x.grad.abs().sum() > 0


def test_projection_net_shape():
    net = ProjectionNet(10, hidden=16, out_dim=4)
    linear = [m for m in net.modules() if isinstance(m, torch.nn.Linear)]
    assert len(linear) == 2
    y = net(torch.randn(5, 10))
    assert y.shape == (5, 4)
    np.testing.assert_allclose(y.norm(dim=1).detach().numpy(), 1, rtol=1e-5)


def test_train_projection_recovers_planted_classes(graph):
    feats, g = graph
    result = train_projection(feats, g, steps=300, seed=0)
    assert result.node_embeddings.shape == (len(g), 32)
    assert result.frame_embeddings.shape == (len(feats), 32)
    assert np.isfinite(result.losses).all()
    labels = kmeans_classes(result.node_embeddings, 4, seed=0)
    assert hungarian_accuracy(labels, g.labels) == 1.0
    again = train_projection(feats, g, steps=300, seed=0)
    np.testing.assert_array_equal(result.node_embeddings, again.node_embeddings)
    per_node = np.stack([feats[g.frame_sequence == i].mean(0) for i in range(len(g))])
    nodes_only = train_projection(per_node, g, steps=100, seed=0)
    assert nodes_only.node_embeddings.shape == (len(g), 32)
