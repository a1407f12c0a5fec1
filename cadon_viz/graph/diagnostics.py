"""How well a similarity graph follows the ground truth, for reports only.

Ground-truth categories are read here to *measure* a graph, never to build one. Every
figure is exact (computed from the walk matrices, not from sampled draws):

* ``edge_precision``: the share of W's total weight on pairs of one category.
* ``positive_*``: where DON+Hard's walk positives land, averaged over uniformly drawn
  anchors: the anchor's own sequence, another sequence of its category, another category.
* ``negative_*``: the same for DON+Soft's negatives (the walker's mix of both branches,
  with a draw of the anchor itself redrawn, as the sampler does).
* ``negative_perplexity``: how many negatives an anchor effectively draws from (the mean over
  anchors of ``exp(entropy)`` of its row of the negative draw; ground truth not needed).
* ``classes_found`` / ``class_purity``: of the graph's discovered classes (no K), when it
  has them: their number and the share of nodes in their class's majority category.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from cadon_viz.graph.store import SimilarityGraph
    from cadon_viz.graph.walks import GraphWalker


LABELS = (
    ("edges", "pairs with W > 0"),
    ("edge_precision", "share of W's weight on same-category edges"),
    ("positive_same_sequence", "walk positives in the anchor's own sequence"),
    ("positive_same_category", "walk positives in another sequence of its category"),
    ("positive_other_category", "walk positives in another category"),
    ("negative_same_category", "DON+Soft negatives of the anchor's category"),
    ("negative_other_category", "DON+Soft negatives of another category"),
    ("negative_perplexity", "nodes an anchor's negatives effectively come from"),
    ("classes_found", "classes found without K (Louvain)"),
    ("class_purity", "purity of those classes"),
)
"""``(key, label)`` of every figure, in the order reports and the app list them."""


def markdown_rows(figures: dict) -> list[str]:
    """``| label | value |`` rows of the figures present (3 decimals for fractions)."""
    rows = []
    for key, label in LABELS:
        value = figures.get(key)
        if value is not None:
            rows.append(f"| {label} | {value:.3f} |" if isinstance(value, float)
                        else f"| {label} | {value} |")
    return rows


def _codes(labels: Sequence[str | None]) -> np.ndarray | None:
    if any(label is None for label in labels):
        return None
    table = {name: i for i, name in enumerate(sorted(set(labels)))}
    return np.array([table[label] for label in labels], dtype=np.int64)


def edge_precision(W: np.ndarray, codes: np.ndarray) -> float | None:
    """Share of the off-diagonal weight of ``W`` on same-category pairs (None if no weight)."""
    w = np.array(W, dtype=np.float64)
    np.fill_diagonal(w, 0.0)
    total = w.sum()
    if total <= 0:
        return None
    return float(w[codes[:, None] == codes[None, :]].sum() / total)


def landing_shares(rows: np.ndarray, codes: np.ndarray) -> dict[str, float]:
    """Mean over anchors of a row-stochastic ``rows`` matrix's mass on: the anchor, its
    category's other nodes, other categories."""
    n = len(codes)
    same = codes[:, None] == codes[None, :]
    eye = np.eye(n, dtype=bool)
    return {
        "same_sequence": float(rows[eye].mean()),
        "same_category": float((rows * (same & ~eye)).sum(1).mean()),
        "other_category": float((rows * ~same).sum(1).mean()),
    }


def perplexity(rows: np.ndarray) -> float:
    """Mean over rows of ``exp(entropy)``: the effective number of nodes a row draws from."""
    logs = np.log(np.where(rows > 0, rows, 1.0))
    return float(np.exp(-(rows * logs).sum(1)).mean())


def class_purity(classes: np.ndarray, codes: np.ndarray) -> float:
    """Share of nodes whose category is the majority category of their class."""
    table = np.zeros((int(classes.max()) + 1, int(codes.max()) + 1), dtype=np.int64)
    np.add.at(table, (classes, codes), 1)
    return float(table.max(1).sum() / len(codes))


def negative_rows(walker: GraphWalker) -> np.ndarray:
    """Distribution of DON+Soft's negative node per anchor, anchor draws redrawn."""
    rows = walker.p * walker.walk_matrix() + (1 - walker.p) * walker.negative
    np.fill_diagonal(rows, 0.0)
    total = rows.sum(1, keepdims=True)
    return np.divide(rows, total, out=np.zeros_like(rows), where=total > 0)


def graph_diagnostics(graph: SimilarityGraph, walker: GraphWalker | None = None,
                      labels: Sequence[str | None] | None = None) -> dict[str, float | None]:
    """The figures of the module docstring.

    Args:
        graph: The graph.
        walker: The walker whose draws are measured (default: ``graph.walker()``).
        labels: Category per node (default: ``graph.labels``).

    Returns:
        ``nodes``, ``edges`` (pairs with W > 0) and ``pairs`` always; the ground-truth
        figures only when every node has a category.
    """
    n = len(graph.names)
    w = np.asarray(graph.W)
    out: dict[str, float | None] = {
        "nodes": n, "pairs": n * (n - 1) // 2,
        "edges": int((np.triu(w, 1) > 0).sum()),
    }
    if graph.classes is not None:
        out["classes_found"] = int(len(np.unique(graph.classes)))
    if n < 2:
        return out
    walker = graph.walker() if walker is None else walker
    out["negative_perplexity"] = perplexity(negative_rows(walker))
    labels = graph.labels if labels is None else labels
    codes = None if labels is None else _codes(labels)
    if codes is None:
        return out
    out["edge_precision"] = edge_precision(w, codes)
    for key, value in landing_shares(walker.walk_matrix(), codes).items():
        out[f"positive_{key}"] = value
    for key, value in landing_shares(negative_rows(walker), codes).items():
        if key != "same_sequence":
            out[f"negative_{key}"] = value
    if graph.classes is not None:
        out["class_purity"] = class_purity(np.asarray(graph.classes), codes)
    return out
