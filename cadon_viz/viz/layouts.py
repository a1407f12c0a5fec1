"""Pure layouts: graph node positions, image grids, point sets fitted into boxes."""

from __future__ import annotations

import numpy as np


def normalise_points(points: np.ndarray, size: float = 1.0) -> np.ndarray:
    """Centres points on the origin and scales their largest extent to ``size``."""
    points = np.asarray(points, np.float64)
    if len(points) == 0:
        return points.copy()
    lo, hi = points.min(axis=0), points.max(axis=0)
    extent = float((hi - lo).max())
    centre = (lo + hi) / 2
    scale = size / extent if extent > 1e-12 else 1.0
    return (points - centre) * scale


def spectral_layout(W: np.ndarray, dim: int = 2) -> np.ndarray:
    """Node positions from the smallest non-trivial eigenvectors of the graph Laplacian.

    Args:
        W: ``(N, N)`` symmetric non-negative edge weights.
        dim: 2 or 3.

    Returns:
        ``(N, dim)`` positions (zeros for fewer than 2 nodes).
    """
    W = np.asarray(W, np.float64)
    n = W.shape[0]
    if n < 2:
        return np.zeros((n, dim))
    from scipy.sparse.csgraph import laplacian

    W = (W + W.T) / 2
    np.fill_diagonal(W, 0.0)
    deg = W.sum(axis=1)
    inv = 1.0 / np.sqrt(np.maximum(deg, 1e-12))
    L = laplacian(W, normed=True)  # I - D^-1/2 W D^-1/2
    isolated = np.flatnonzero(deg <= 1e-12)
    L[isolated, isolated] = 1.0  # scipy puts 0 there; 1 keeps unconnected nodes off the bottom
    _, vecs = np.linalg.eigh(L)
    pos = vecs[:, 1 : 1 + dim] * inv[:, None]
    if pos.shape[1] < dim:
        pos = np.c_[pos, np.zeros((n, dim - pos.shape[1]))]
    return pos


def force_layout(
    W: np.ndarray, dim: int = 2, iterations: int = 200, seed: int = 0
) -> np.ndarray:
    """Fruchterman-Reingold layout weighted by ``W``, started from the spectral one.

    Strongly connected nodes attract in proportion to their weight; every pair
    repels. Deterministic for a seed. Returns ``(N, dim)`` positions in ``[-0.5, 0.5]``.
    """
    W = np.asarray(W, np.float64)
    n = W.shape[0]
    if n == 0:
        return np.zeros((0, dim))
    if n == 1:
        return np.zeros((1, dim))
    W = (W + W.T) / 2
    np.fill_diagonal(W, 0.0)
    wmax = W.max()
    Wn = W / wmax if wmax > 0 else W
    rng = np.random.default_rng(seed)
    pos = normalise_points(spectral_layout(W, dim)) + rng.normal(0, 1e-3, (n, dim))
    k = 1.0 / np.sqrt(n)
    temperature = 0.1
    for _ in range(iterations):
        delta = pos[:, None, :] - pos[None, :, :]
        dist = np.linalg.norm(delta, axis=-1) + 1e-9
        repulse = (k * k / dist**2)[..., None] * delta
        attract = (Wn * dist / k)[..., None] * delta
        disp = (repulse - attract).sum(axis=1)
        length = np.linalg.norm(disp, axis=1, keepdims=True) + 1e-9
        pos = pos + disp / length * np.minimum(length, temperature)
        temperature *= 0.98
    return normalise_points(pos)


def grid_centres(
    rows: int, cols: int, cell_width: float, cell_height: float, gap: float
) -> np.ndarray:
    """``(rows, cols, 2)`` cell centres ``(x, y)`` of a grid whose top-left cell is at the origin.

    ``x`` grows to the right, ``y`` grows upwards (so rows go down in ``-y``).
    """
    xs = np.arange(cols) * (cell_width + gap)
    ys = -np.arange(rows) * (cell_height + gap)
    gx, gy = np.meshgrid(xs, ys)
    return np.stack([gx, gy], axis=-1)


def edge_list(W: np.ndarray, threshold: float = 0.0, max_edges: int = 2000) -> np.ndarray:
    """Upper-triangle edges ``(E, 2)`` with weight above ``threshold``, heaviest first."""
    W = np.asarray(W, np.float64)
    iu, ju = np.triu_indices(W.shape[0], k=1)
    w = W[iu, ju]
    keep = w > threshold
    iu, ju, w = iu[keep], ju[keep], w[keep]
    order = np.argsort(-w, kind="stable")[:max_edges]
    return np.stack([iu[order], ju[order]], axis=1)
