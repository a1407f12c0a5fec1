"""Classes of sequences: K-means with a given K, discovery without K, and agreement scores.

* :func:`kmeans_classes`: K-means of per-node embeddings into K classes (DON+Hard).
* :func:`discover_classes`: no K needed (the paper lists a fixed K as a limitation):
  Louvain or greedy modularity communities of the weighted graph W, or HDBSCAN on the W-
  distances.
* :func:`agreement` / :func:`hungarian_accuracy`: how well predicted classes match the ground
  truth (adjusted Rand index, normalised mutual information, Hungarian-matched accuracy).

The DON+Hard projection net (:class:`ProjectionNet`, :func:`triplet_loss`,
:func:`train_projection`) lives in ``projection.py`` and is re-exported here.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.optimize import linear_sum_assignment

from cadon_viz.graph.projection import (
    ProjectionNet,
    ProjectionResult,
    train_projection,
    triplet_loss,
)

DiscoveryMethod = Literal["louvain", "greedy", "hdbscan"]

__all__ = [
    "Agreement",
    "ClassDiscovery",
    "ProjectionNet",
    "ProjectionResult",
    "agreement",
    "discover_classes",
    "fit_kmeans",
    "hungarian_accuracy",
    "hungarian_mapping",
    "kmeans_classes",
    "train_projection",
    "triplet_loss",
]


def _codes(values: Sequence[Hashable] | np.ndarray) -> tuple[np.ndarray, int]:
    """Integer codes of arbitrary hashable labels (first appearance order) and their count."""
    table: dict[Hashable, int] = {}
    codes = np.array([table.setdefault(v, len(table)) for v in np.asarray(values).tolist()])
    return codes.astype(np.int64), len(table)


def contingency(pred: Sequence[Hashable], true: Sequence[Hashable]) -> np.ndarray:
    """``(n_pred_classes, n_true_classes)`` counts of items per (predicted, true) label pair."""
    p, n_p = _codes(pred)
    t, n_t = _codes(true)
    if len(p) != len(t):
        raise ValueError(f"{len(p)} predictions for {len(t)} true labels")
    table = np.zeros((n_p, n_t), dtype=np.int64)
    np.add.at(table, (p, t), 1)
    return table


def hungarian_accuracy(pred: Sequence[Hashable], true: Sequence[Hashable]) -> float:
    """Accuracy after the best one-to-one mapping of predicted classes to true classes.

    Labels may be any hashable values (ints, strings); the two sets of labels need not have
    the same size: unmatched predicted classes count as wrong.

    Args:
        pred: Predicted class per item.
        true: True class per item.

    Returns:
        Fraction of items whose predicted class maps to their true class (1.0 for no items).
    """
    table = contingency(pred, true)
    if table.sum() == 0:
        return 1.0
    rows, cols = linear_sum_assignment(table, maximize=True)
    return float(table[rows, cols].sum() / table.sum())


def hungarian_mapping(pred: np.ndarray, true: np.ndarray) -> dict[int, int]:
    """Predicted class -> true class by the one-to-one assignment that agrees most often.

    Args:
        pred: ``(n,)`` non-negative int predicted class per item.
        true: ``(n,)`` non-negative int true class per item.

    Returns:
        The assignment; a predicted class left without a true class is not a key.
    """
    pred, true = np.asarray(pred, dtype=np.int64), np.asarray(true, dtype=np.int64)
    table = np.zeros((pred.max() + 1, true.max() + 1), dtype=np.int64)
    np.add.at(table, (pred, true), 1)
    rows, cols = linear_sum_assignment(table, maximize=True)
    return {int(r): int(c) for r, c in zip(rows, cols, strict=True)}


@dataclass(frozen=True)
class Agreement:
    """Agreement of predicted classes with ground truth over the labelled items.

    Attributes:
        n_items: Items with a known true label (the others are skipped).
        n_pred: Distinct predicted classes among them.
        n_true: Distinct true classes among them.
        ari: Adjusted Rand index.
        nmi: Normalised mutual information.
        accuracy: Hungarian-matched accuracy.
    """

    n_items: int
    n_pred: int
    n_true: int
    ari: float
    nmi: float
    accuracy: float

    def __str__(self) -> str:
        return (
            f"{self.n_pred} classes found for {self.n_true} true over {self.n_items} nodes: "
            f"ARI {self.ari:.3f}, NMI {self.nmi:.3f}, accuracy {self.accuracy:.3f}"
        )


def agreement(pred: Sequence[Hashable], true: Sequence[Hashable | None]) -> Agreement:
    """ARI, NMI and Hungarian accuracy of ``pred`` against ``true`` (``None`` = unknown)."""
    from sklearn.metrics import adjusted_rand_score, normalized_mutual_info_score

    pred, true = list(pred), list(true)
    if len(pred) != len(true):
        raise ValueError(f"{len(pred)} predictions for {len(true)} true labels")
    keep = [i for i, t in enumerate(true) if t is not None]
    p = _codes([pred[i] for i in keep])[0] if keep else np.zeros(0, np.int64)
    t = _codes([true[i] for i in keep])[0] if keep else np.zeros(0, np.int64)
    if not keep:
        return Agreement(0, 0, 0, float("nan"), float("nan"), float("nan"))
    return Agreement(
        n_items=len(keep),
        n_pred=len(set(p.tolist())),
        n_true=len(set(t.tolist())),
        ari=float(adjusted_rand_score(t, p)),
        nmi=float(normalized_mutual_info_score(t, p)),
        accuracy=hungarian_accuracy(p, t),
    )


def fit_kmeans(x: np.ndarray, k: int, seed: int = 0, n_init: int = 10):
    """scikit-learn's K-means fitted to ``(n, D)`` points (their dtype kept) with
    ``min(k, n)`` clusters; its ``predict`` assigns new points."""
    from sklearn.cluster import KMeans

    k = max(1, min(int(k), len(x)))
    return KMeans(n_clusters=k, n_init=n_init, random_state=seed).fit(x)


def kmeans_classes(embeddings: np.ndarray, k: int, seed: int = 0, n_init: int = 10) -> np.ndarray:
    """K-means of ``(n, D)`` per-node embeddings into ``min(k, n)`` classes; ``(n,)`` int64."""
    x = np.asarray(embeddings, dtype=np.float64)
    return _relabel(fit_kmeans(x, k, seed, n_init).labels_)


def _relabel(labels: np.ndarray) -> np.ndarray:
    """Renumbers classes by decreasing size, ties by first node, so labels are canonical."""
    labels = np.asarray(labels)
    ids = sorted(set(labels.tolist()), key=lambda c: (-(labels == c).sum(), np.argmax(labels == c)))
    lookup = {c: i for i, c in enumerate(ids)}
    return np.array([lookup[c] for c in labels.tolist()], dtype=np.int64)


@dataclass(frozen=True, eq=False)
class ClassDiscovery:
    """Classes found without a given K.

    Attributes:
        labels: ``(n,)`` int64 class per node, 0 = largest class.
        method: How they were found.
        n_noise: Nodes HDBSCAN called noise (each became a class of its own); 0 otherwise.
    """

    labels: np.ndarray
    method: DiscoveryMethod
    n_noise: int = 0

    @property
    def n_classes(self) -> int:
        return int(self.labels.max()) + 1 if len(self.labels) else 0


def discover_classes(
    W: np.ndarray,
    W_minus: np.ndarray | None = None,
    method: DiscoveryMethod = "louvain",
    seed: int = 0,
    resolution: float = 1.0,
    min_cluster_size: int = 2,
) -> ClassDiscovery:
    """Finds classes of sequences without knowing how many there are.

    Args:
        W: ``(n, n)`` graph weights (used by ``louvain`` and ``greedy``).
        W_minus: ``(n, n)`` distances (needed by ``hdbscan``).
        method: ``louvain`` (networkx Louvain, seeded), ``greedy`` (greedy modularity,
            deterministic) or ``hdbscan`` (sklearn HDBSCAN on W- as a precomputed metric).
        seed: Seed of the Louvain node order.
        resolution: Modularity resolution (> 1 gives more, smaller classes).
        min_cluster_size: HDBSCAN's smallest class.

    Returns:
        The classes. Nodes without any edge form classes of their own.
    """
    n = len(W)
    if n == 0:
        return ClassDiscovery(np.zeros(0, np.int64), method)
    if method == "hdbscan":
        from sklearn.cluster import HDBSCAN

        if W_minus is None:
            raise ValueError("hdbscan needs W_minus")
        if n < 2:
            return ClassDiscovery(np.zeros(1, np.int64), method)
        d = np.asarray(W_minus, dtype=np.float64)
        size = max(2, min(min_cluster_size, n))
        raw = HDBSCAN(metric="precomputed", min_cluster_size=size, copy=True).fit(d).labels_
        noise = raw < 0
        raw = np.where(noise, raw.max() + 1 + np.cumsum(noise), raw)
        return ClassDiscovery(_relabel(raw), method, int(noise.sum()))
    import networkx as nx

    w = np.array(W, dtype=np.float64)
    np.fill_diagonal(w, 0.0)
    graph = nx.from_numpy_array(w)
    if method == "louvain":
        parts = nx.community.louvain_communities(
            graph, weight="weight", resolution=resolution, seed=seed
        )
    elif method == "greedy":
        parts = nx.community.greedy_modularity_communities(
            graph, weight="weight", resolution=resolution
        )
    else:
        raise ValueError(f"unknown method {method!r} (louvain, greedy or hdbscan)")
    labels = np.empty(n, dtype=np.int64)
    for c, part in enumerate(parts):
        labels[list(part)] = c
    return ClassDiscovery(_relabel(labels), method)
