"""Random walks on the similarity graph: likely-similar and likely-dissimilar sequences.

**Similar** (probability ``p``): a walk of ``length`` steps from the anchor with the
transition matrix ``P = W / rowsum(W)``. A node whose row of W is all zero (no neighbour is
similar enough) moves uniformly to any *other* node, so the walk never gets stuck; with a
single node it stays put. After several steps the walk may come back to the anchor, which is
the most similar sequence of all; callers that need another sequence can reject that case.

**Dissimilar** (probability ``1 - p``): one node ``j != anchor`` drawn with probability
proportional to the confidence ``c(anchor, j)``, the min-max normalised W- (uniform over the
others if that row is all zero). Why W- and not ``1 - P``: ``P`` is sparse, so ``1 - P`` is
nearly 1 for almost every node and would draw nearly uniform negatives, similar ones
included; ``c`` is large exactly for the pairs whose local centroids are far apart, and it is
also the weight the training losses put on such a negative, so the pairs that would count
most are the ones drawn most. The pair with the smallest W- has ``c = 0`` and is never drawn.

Every sample returns the node, ``c(anchor, node)`` and which branch produced it. Draws come
from a ``numpy.random.Generator`` only, so a seed fixes them. :meth:`GraphWalker.distribution`
gives the exact output distribution of :meth:`GraphWalker.sample`, which the tests check the
sampler against.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

if TYPE_CHECKING:
    from cadon_viz.graph.similarity import SimilarityGraph


def _row_normalise(weights: np.ndarray, zero_rows: Literal["uniform", "self"]) -> np.ndarray:
    w = np.array(weights, dtype=np.float64)
    n = len(w)
    if w.shape != (n, n):
        raise ValueError(f"expected a square matrix, got {w.shape}")
    if (w < 0).any() or not np.isfinite(w).all():
        raise ValueError("weights must be finite and non-negative")
    np.fill_diagonal(w, 0.0)
    total = w.sum(1)
    dead = total <= 0
    if zero_rows == "uniform" and n > 1:
        w[dead] = 1.0
        w[dead, np.flatnonzero(dead)] = 0.0
    else:
        w[dead, np.flatnonzero(dead)] = 1.0
    return w / w.sum(1, keepdims=True)


def transition_matrix(
    W: np.ndarray, zero_rows: Literal["uniform", "self"] = "uniform"
) -> np.ndarray:
    """Row-stochastic transition matrix of the similar walk.

    Args:
        W: ``(n, n)`` non-negative weights; the diagonal is ignored.
        zero_rows: For a row without weight: ``"uniform"`` over the other nodes (self when
            ``n = 1``) or ``"self"`` (stay).

    Returns:
        ``(n, n)`` float64, rows summing to 1.
    """
    return _row_normalise(W, zero_rows)


def dissimilar_matrix(confidence: np.ndarray) -> np.ndarray:
    """Row-stochastic distribution of the dissimilar draw: ``Q[a, j] ~ c(a, j)``, ``j != a``."""
    return _row_normalise(confidence, "uniform")


def _draw(cdf: np.ndarray, rows: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Inverse-CDF draw of one column per ``rows`` entry; zero-probability columns never win."""
    return (cdf[rows] <= u[:, None]).sum(1)


def _cdf(prob: np.ndarray) -> np.ndarray:
    cdf = np.cumsum(prob, axis=1)
    return cdf / cdf[:, -1:]


@dataclass(frozen=True)
class WalkSample:
    """One draw: the sampled node, ``c(anchor, node)`` and whether it came from the walk."""

    node: int
    confidence: float
    similar: bool


@dataclass(frozen=True, eq=False)
class GraphWalker:
    """Sampler of likely-similar / likely-dissimilar nodes (see the module docstring).

    Attributes:
        transition: ``(n, n)`` row-stochastic walk matrix P.
        negative: ``(n, n)`` row-stochastic dissimilar matrix Q.
        confidence: ``(n, n)`` confidence c.
        p: Probability of the similar branch.
        length: Walk length L (>= 1).
    """

    transition: np.ndarray
    negative: np.ndarray
    confidence: np.ndarray
    p: float = 0.5
    length: int = 1

    def __post_init__(self) -> None:
        if not 0.0 <= self.p <= 1.0:
            raise ValueError(f"p must lie in [0, 1], got {self.p}")
        if self.length < 1:
            raise ValueError(f"length must be >= 1, got {self.length}")

    @staticmethod
    def from_weights(
        W: np.ndarray, confidence: np.ndarray, p: float = 0.5, length: int = 1
    ) -> GraphWalker:
        """Walker from a weight matrix and a confidence matrix."""
        c = np.asarray(confidence, dtype=np.float64)
        return GraphWalker(transition_matrix(W), dissimilar_matrix(c), c, p, length)

    @staticmethod
    def from_graph(graph: SimilarityGraph, p: float = 0.5, length: int = 1) -> GraphWalker:
        """Walker on a :class:`SimilarityGraph`."""
        return GraphWalker.from_weights(graph.W, graph.confidence, p, length)

    @property
    def n(self) -> int:
        return len(self.transition)

    def walk_matrix(self) -> np.ndarray:
        """``P^L``: distribution of the similar branch's end node per anchor."""
        return np.linalg.matrix_power(self.transition, self.length)

    def distribution(self, anchor: int) -> np.ndarray:
        """Exact probabilities of the nodes :meth:`sample` returns for ``anchor``."""
        return self.p * self.walk_matrix()[anchor] + (1 - self.p) * self.negative[anchor]

    def similar_many(self, anchors: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """End nodes of one ``length``-step walk from each anchor."""
        cdf = _cdf(self.transition)
        node = np.asarray(anchors, dtype=np.int64).copy()
        for _ in range(self.length):
            node = _draw(cdf, node, rng.random(len(node)))
        return node

    def dissimilar_many(self, anchors: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One dissimilar node per anchor, drawn from Q."""
        anchors = np.asarray(anchors, dtype=np.int64)
        return _draw(_cdf(self.negative), anchors, rng.random(len(anchors)))

    def sample_many(
        self, anchors: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`sample`.

        Returns:
            ``(nodes (m,) int64, confidence (m,) float64, similar (m,) bool)``.
        """
        anchors = np.asarray(anchors, dtype=np.int64)
        similar = rng.random(len(anchors)) < self.p
        nodes = np.where(
            similar, self.similar_many(anchors, rng), self.dissimilar_many(anchors, rng)
        )
        return nodes, self.confidence[anchors, nodes], similar

    def sample(self, anchor: int, rng: np.random.Generator) -> WalkSample:
        """With probability ``p`` a walked (similar) node, else a dissimilar one."""
        nodes, conf, similar = self.sample_many(np.array([anchor]), rng)
        return WalkSample(int(nodes[0]), float(conf[0]), bool(similar[0]))
