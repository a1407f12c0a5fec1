"""Random walks on the similarity graph: likely-similar and likely-dissimilar sequences.

**Similar** (probability ``p``): a walk of ``length`` steps from the anchor with the
transition matrix ``P = W / rowsum(W)``. A node whose row of W is all zero (no neighbour is
similar enough) stays where it is, as in RWS: the most similar sequence of a sequence
without neighbours is itself. After several steps the walk may come back to the anchor;
callers that need another sequence can reject that case.

**Dissimilar** (probability ``1 - p``): one node ``j != anchor``, drawn by one of two rules:

* ``"confidence"`` (default): in proportion to ``c(anchor, j)^gamma``, a power of the
  confidence (the min-max normalised W-; uniform over the others if that row is all zero).
  ``gamma = 1`` draws in proportion to c; a larger ``gamma`` leans the draw towards the
  pairs the graph is surest about. The pair with the smallest W- has ``c = 0`` and is
  never drawn. The confidence enters through the draw only (the loss weight is 1): in
  expectation this is a uniform draw weighted by ``c^gamma / mean_j c(anchor, j)^gamma``,
  not by the paper's ``c`` (for ``gamma = 1``, by ``c`` up to that per-anchor factor).
* ``"complement"``: in proportion to ``1 - P^L(anchor, j)``, the paper's ``1 - p`` (RWS
  draws from rows of ``1 - P^3``), with the loss weight ``c(anchor, j)``. Where P is sparse,
  ``1 - P^L`` is nearly 1 for almost every node, so this draw is close to uniform.

Every sample returns the node, its loss weight (``c(anchor, node)`` for the similar branch
and the complement draw, 1 for the confidence draw) and which branch produced it. Draws
come from a ``numpy.random.Generator`` only, so a seed fixes them.
:meth:`GraphWalker.distribution` gives the exact output distribution of
:meth:`GraphWalker.sample`, which the tests check the sampler against.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from cadon_viz.graph.config import GraphConfig


class WalkableGraph(Protocol):
    """What a walker reads from a graph (a :class:`cadon_viz.graph.store.SimilarityGraph`
    is one): the weights, the confidence and the configuration with the walk settings."""

    W: np.ndarray
    confidence: np.ndarray
    config: GraphConfig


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
    W: np.ndarray, zero_rows: Literal["uniform", "self"] = "self"
) -> np.ndarray:
    """Row-stochastic transition matrix of the similar walk.

    Args:
        W: ``(n, n)`` non-negative weights; the diagonal is ignored.
        zero_rows: For a row without weight: ``"self"`` (stay, the default) or
            ``"uniform"`` over the other nodes (self when ``n = 1``).

    Returns:
        ``(n, n)`` float64, rows summing to 1.
    """
    return _row_normalise(W, zero_rows)


def dissimilar_matrix(confidence: np.ndarray, power: float = 1.0) -> np.ndarray:
    """Row-stochastic dissimilar draw ``Q[a, j] ~ c(a, j)^power``, ``j != a``."""
    c = np.asarray(confidence, dtype=np.float64)
    if power <= 0 or not np.isfinite(power):
        raise ValueError(f"the confidence power must be finite and > 0, got {power}")
    return _row_normalise(np.power(np.clip(c, 0.0, None), power), "uniform")


def complement_matrix(walk: np.ndarray) -> np.ndarray:
    """Row-stochastic ``Q[a, j] ~ 1 - P^L(a, j)``, ``j != a`` (``walk`` is ``P^L``)."""
    return _row_normalise(np.clip(1.0 - np.asarray(walk, dtype=np.float64), 0.0, 1.0),
                          "uniform")


def _draw(cdf: np.ndarray, rows: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Inverse-CDF draw of one column per ``rows`` entry; zero-probability columns never win."""
    return (cdf[rows] <= u[:, None]).sum(1)


def _cdf(prob: np.ndarray) -> np.ndarray:
    cdf = np.cumsum(prob, axis=1)
    return cdf / cdf[:, -1:]


@dataclass(frozen=True)
class WalkSample:
    """One draw: the sampled node, its loss weight and whether it came from the walk."""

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
        negatives: Rule of the dissimilar draw, ``"confidence"`` or ``"complement"``.
        negative_power: ``gamma`` of the confidence draw.
    """

    transition: np.ndarray
    negative: np.ndarray
    confidence: np.ndarray
    p: float = 0.5
    length: int = 1
    negatives: Literal["confidence", "complement"] = "confidence"
    negative_power: float = 6.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.p <= 1.0:
            raise ValueError(f"p must lie in [0, 1], got {self.p}")
        if self.length < 1:
            raise ValueError(f"length must be >= 1, got {self.length}")
        if self.negatives not in ("confidence", "complement"):
            raise ValueError(f"negatives must be confidence or complement, got "
                             f"{self.negatives!r}")

    @staticmethod
    def from_weights(
        W: np.ndarray, confidence: np.ndarray, p: float = 0.5, length: int = 1,
        negatives: Literal["confidence", "complement"] = "confidence",
        negative_power: float = 6.0,
    ) -> GraphWalker:
        """Walker from a weight matrix and a confidence matrix."""
        c = np.asarray(confidence, dtype=np.float64)
        P = transition_matrix(W)
        if negatives == "complement":
            Q = complement_matrix(np.linalg.matrix_power(P, max(1, length)))
        else:
            Q = dissimilar_matrix(c, negative_power)
        return GraphWalker(P, Q, c, p, length, negatives, negative_power)

    @staticmethod
    def from_graph(graph: WalkableGraph, p: float | None = None, length: int | None = None,
                   negatives: Literal["confidence", "complement"] | None = None,
                   negative_power: float | None = None) -> GraphWalker:
        """Walker on a graph (a ``SimilarityGraph``); unset options come from ``graph.config``."""
        cfg = graph.config
        return GraphWalker.from_weights(
            graph.W, graph.confidence, cfg.walk_p if p is None else p,
            cfg.walk_length if length is None else length,
            cfg.negatives if negatives is None else negatives,
            cfg.negative_power if negative_power is None else negative_power,
        )

    @property
    def n(self) -> int:
        return len(self.transition)

    def walk_matrix(self) -> np.ndarray:
        """``P^L``: distribution of the similar branch's end node per anchor."""
        return np.linalg.matrix_power(self.transition, self.length)

    def distribution(self, anchor: int) -> np.ndarray:
        """Exact probabilities of the nodes :meth:`sample` returns for ``anchor``."""
        return self.p * self.walk_matrix()[anchor] + (1 - self.p) * self.negative[anchor]

    def negative_weight(self, anchors: np.ndarray, nodes: np.ndarray) -> np.ndarray:
        """Loss weight of dissimilar draws: 1 for ``"confidence"`` (c was the draw), else c."""
        if self.negatives == "confidence":
            return np.ones(len(np.asarray(nodes)))
        return self.confidence[np.asarray(anchors), np.asarray(nodes)]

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
            ``(nodes (m,) int64, weight (m,) float64, similar (m,) bool)``.
        """
        anchors = np.asarray(anchors, dtype=np.int64)
        similar = rng.random(len(anchors)) < self.p
        nodes = np.where(
            similar, self.similar_many(anchors, rng), self.dissimilar_many(anchors, rng)
        )
        weight = np.where(similar, self.confidence[anchors, nodes],
                          self.negative_weight(anchors, nodes))
        return nodes, weight, similar

    def sample(self, anchor: int, rng: np.random.Generator) -> WalkSample:
        """With probability ``p`` a walked (similar) node, else a dissimilar one."""
        nodes, weight, similar = self.sample_many(np.array([anchor]), rng)
        return WalkSample(int(nodes[0]), float(weight[0]), bool(similar[0]))
