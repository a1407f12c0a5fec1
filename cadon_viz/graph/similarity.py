"""The similarity graph over training sequences (one node per sequence).

Given per-frame features and the sequence of every frame:

* **Local K-means**: ``N_l`` (5) centroids per sequence, fewer for shorter sequences.
* **Global K-means**: ``N_g`` (300) clusters over all frames, capped by the number of frames;
  each sequence gets a histogram ``H[i, g]`` of its frames over the global clusters.
* **W-(i, j)**: the minimal sum of Euclidean distances between the local centroids of ``i``
  and ``j`` under a one-to-one (Hungarian) matching, divided by the number of matched pairs
  ``min(n_i, n_j)`` and by the feature dimension ``F``. ``W-(i, i) = 0``.
* **W+(i, j)**: how many cross-sequence frame pairs fall in one global cluster. With
  ``H[i, g]`` the number of ``i``'s frames in global cluster ``g``:

  - ``"count"`` (default, the paper's and RWS's definition): ``W+(i, j) = sum_g H[i, g]
    H[j, g]``, the number of frame pairs (one frame of ``i``, one of ``j``) that share a
    global cluster; lambda is added once per such pair;
  - ``"cooccurrence"``: the same count divided by ``n_i n_j``, the fraction of those pairs
    (in [0, 1]: with lambda = 0.1, ``lambda W+`` can never pass 0.1), or
  - ``"intersection"``: ``sum_g min(h_i[g], h_j[g])`` with ``h_i = H[i] / n_i``, the
    histogram intersection (in [0, 1]).

  All come from the ``n x N_g`` histograms, never a frames x frames matrix.
  With ``GraphConfig.scale = "rms"`` W- is measured after scaling all features
  by one global factor that gives them unit mean variance per dimension (see
  :class:`GraphConfig`); ``SimilarityGraph.feature_scale`` records the factor.
* **W = max(lambda W+ - W-, 0)** off the diagonal, ``W(i, i) = 0`` (a walk should move).
* **Confidence c** = W- min-max normalised over the off-diagonal pairs, in [0, 1]: how sure
  the graph is that two sequences differ. ``c(i, i) = 0``; if every off-diagonal W- is equal
  there is no evidence to rank pairs, and every off-diagonal ``c`` is 1.

All local centroids (mean-centred) are stacked and their pairwise distances computed in one
matrix product; memory is ``(n N_l)^2`` float32 (100 MB at n = 1,000). The ``n (n - 1) / 2``
small assignment problems are solved in vectorised chunks (see ``assignment.py``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from cadon_viz.graph.assignment import batched_min_assignment
from cadon_viz.graph.config import GraphConfig, WPlusKind
from cadon_viz.graph.kmeans import Progress, global_kmeans, local_kmeans
from cadon_viz.graph.store import SimilarityGraph


def centroid_distances(centroids: np.ndarray) -> np.ndarray:
    """Euclidean distances between all local centroids, ``(n, k, F) -> (n, n, k, k)``.

    One matrix product over the stacked centroids (centred on their mean for accuracy).
    """
    n, k, dim = centroids.shape
    flat = torch.from_numpy(np.ascontiguousarray(centroids, dtype=np.float32)).reshape(-1, dim)
    flat = flat - flat.mean(0, keepdim=True)
    sq = (flat * flat).sum(1)
    d2 = torch.addmm(sq[:, None] + sq[None, :], flat, flat.T, alpha=-2)
    dist = d2.clamp_min_(0).sqrt_().numpy()
    return dist.reshape(n, k, n, k).transpose(0, 2, 1, 3)


def w_minus(centroids: np.ndarray, counts: np.ndarray, chunk: int = 1 << 16) -> np.ndarray:
    """W- from local centroids (see the module docstring).

    Args:
        centroids: ``(n, k, F)`` local centroids; node ``i``'s first ``counts[i]`` are real.
        counts: ``(n,)`` number of real centroids per node (1..k).
        chunk: Assignment problems per vectorised batch.

    Returns:
        ``(n, n)`` float64 symmetric, zero diagonal.
    """
    n, _, dim = centroids.shape
    counts = np.asarray(counts, dtype=np.int64)
    dist = centroid_distances(centroids)
    out = np.zeros((n, n))
    iu, ju = np.triu_indices(n, 1)
    for s in range(0, len(iu), chunk):
        i, j = iu[s : s + chunk], ju[s : s + chunk]
        value, _ = batched_min_assignment(dist[i, j], counts[i], counts[j])
        out[i, j] = value / (np.minimum(counts[i], counts[j]) * dim)
    return out + out.T


def w_plus(histograms: np.ndarray, kind: WPlusKind = "count") -> np.ndarray:
    """W+ from per-node global-cluster histograms (see the module docstring).

    Args:
        histograms: ``(n, N_g)`` frame counts per node and global cluster.
        kind: ``"count"``, ``"cooccurrence"`` or ``"intersection"``.

    Returns:
        ``(n, n)`` float64 symmetric (diagonal included as computed): frame-pair counts for
        ``"count"``, values in [0, 1] otherwise.
    """
    counts = np.asarray(histograms, dtype=np.float64)
    if kind == "count":
        return counts @ counts.T
    h = counts / np.maximum(counts.sum(1, keepdims=True), 1e-300)
    if kind == "cooccurrence":
        return h @ h.T
    if kind == "intersection":
        out = np.empty((len(h), len(h)))
        step = max(1, (1 << 24) // max(1, h.size))
        for s in range(0, len(h), step):
            out[s : s + step] = np.minimum(h[s : s + step, None, :], h[None, :, :]).sum(-1)
        return out
    raise ValueError(f"unknown W+ kind {kind!r} (count, cooccurrence or intersection)")


def combine(wp: np.ndarray, wm: np.ndarray, lam: float = 0.1) -> np.ndarray:
    """``W = max(lam W+ - W-, 0)`` with a zero diagonal."""
    w = np.maximum(lam * wp - wm, 0.0)
    np.fill_diagonal(w, 0.0)
    return w


def confidence(wm: np.ndarray) -> np.ndarray:
    """W- min-max normalised over off-diagonal pairs; zero diagonal (see the module docstring)."""
    n = len(wm)
    off = ~np.eye(n, dtype=bool)
    c = np.zeros((n, n))
    if n < 2:
        return c
    lo, hi = wm[off].min(), wm[off].max()
    c[off] = (wm[off] - lo) / (hi - lo) if hi > lo else 1.0
    return c


def histograms(sequence: np.ndarray, clusters: np.ndarray, n_nodes: int, k: int) -> np.ndarray:
    """``(n_nodes, k)`` int64 counts of every node's frames per global cluster."""
    flat = np.asarray(sequence, dtype=np.int64) * k + np.asarray(clusters, dtype=np.int64)
    return np.bincount(flat, minlength=n_nodes * k).reshape(n_nodes, k)


def build_similarity_graph(
    features: np.ndarray,
    sequence: np.ndarray,
    names: Sequence[str] | None = None,
    labels: Sequence[str | None] | None = None,
    objects: Sequence[str | None] | None = None,
    config: GraphConfig | None = None,
    featuriser: str = "",
    progress: Progress | None = None,
) -> SimilarityGraph:
    """Builds the similarity graph from per-frame features.

    Args:
        features: ``(N, F)`` float32 frame features.
        sequence: ``(N,)`` integer node id of every frame, in ``[0, n)``; every node needs at
            least one frame.
        names: ``n`` node names (default ``"0", "1", ...``).
        labels: Optional ground-truth category per node.
        objects: Optional ground-truth object instance per node.
        config: Build parameters (default :class:`GraphConfig`).
        featuriser: Recorded in the graph.
        progress: Optional ``(stage, done, total)`` callback.

    Returns:
        The graph. Deterministic for ``config.seed`` (and a fixed torch thread count).

    Raises:
        ValueError: on inconsistent shapes or a node without frames.
    """
    features = np.ascontiguousarray(features, dtype=np.float32)
    sequence = np.asarray(sequence, dtype=np.int64)
    if features.ndim != 2 or sequence.shape != (features.shape[0],):
        raise ValueError(f"features {features.shape} and sequence {sequence.shape} disagree")
    if len(sequence) == 0:
        raise ValueError("no frames")
    if sequence.min() < 0:
        raise ValueError("sequence ids must be >= 0")
    n = int(sequence.max()) + 1 if names is None else len(names)
    sizes = np.bincount(sequence, minlength=n)
    if len(sizes) > n or (sizes == 0).any():
        raise ValueError(f"every node in [0, {n}) needs at least one frame and no more nodes")
    names = tuple(str(i) for i in range(n)) if names is None else tuple(names)
    for what, seq in (("labels", labels), ("objects", objects)):
        if seq is not None and len(seq) != n:
            raise ValueError(f"{what} has {len(seq)} entries for {n} nodes")
    cfg = GraphConfig() if config is None else config
    centroids, counts = local_kmeans(
        features, sequence, n, cfg.n_local, cfg.local_iters, cfg.seed, progress=progress
    )
    g_centres, clusters = global_kmeans(
        features, cfg.n_global, cfg.seed, cfg.global_sample_factor,
        cfg.global_sample_iters, cfg.global_full_iters, progress=progress,
    )
    hist = histograms(sequence, clusters, n, len(g_centres))
    if progress is not None:
        progress("weights", 0, 1)
    scale = feature_scale(features) if cfg.scale == "rms" else 1.0
    wm = w_minus(centroids, counts) * scale
    wp = w_plus(hist, cfg.w_plus)
    if progress is not None:
        progress("weights", 1, 1)
    return SimilarityGraph(
        names=names,
        W=combine(wp, wm, cfg.lam),
        W_minus=wm,
        W_plus=wp,
        confidence=confidence(wm),
        local_centroids=centroids,
        local_counts=counts,
        global_centroids=g_centres,
        global_histograms=hist,
        frame_sequence=sequence,
        frame_clusters=clusters.astype(np.int64),
        labels=None if labels is None else tuple(labels),
        objects=None if objects is None else tuple(objects),
        config=cfg,
        featuriser=featuriser,
        feature_scale=scale,
    )


def feature_scale(features: np.ndarray, max_rows: int = 4096) -> float:
    """``1 / sqrt(mean over dimensions of the per-dimension variance)``; 1 for constant data.

    Estimated on at most ``max_rows`` evenly strided frames: one number from millions of
    values (4,096 x F) is accurate to well under a percent, and this stays cheap at any N.
    """
    x = np.asarray(features)[:: max(1, -(-len(features) // max_rows))]
    if len(x) < 2:
        return 1.0
    var = float(torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32)).double().var(0).mean())
    return 1.0 / np.sqrt(var) if var > 0 else 1.0
