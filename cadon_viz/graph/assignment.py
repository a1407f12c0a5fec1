"""Many small linear assignment problems solved at once by enumerating permutations.

For ``k`` <= 6 centroids per side there are at most ``k! = 720`` permutations, so the optimum
of every ``k x k`` problem is the minimum over a fixed list. Writing each permutation as a
0/1 column over the flattened ``k*k`` cost, the costs of all permutations of all problems are
one matrix product ``(P, k*k) @ (k*k, k!)`` followed by a row-wise argmin; the winning
permutation's cost is then re-summed exactly from the gathered entries, in row order, so the
result equals the cost of the matching ``scipy.optimize.linear_sum_assignment`` finds (up to
ties, which have equal cost).

Unequal sizes (``a`` rows, ``b`` columns, ``a != b``) are padded to ``k x k``: the dummy rows
or columns of the larger side are free (cost 0) and the smaller side's real entries may not be
matched to a dummy (a large finite penalty, so that the matrix product never meets
``0 * inf``). The minimum over permutations of the padded matrix is then the minimum over
injections of the smaller side into the larger one, i.e. the rectangular optimum with
``min(a, b)`` matched pairs.
"""

from __future__ import annotations

import functools
import itertools

import numpy as np

MAX_ENUMERATED = 6
_PENALTY = 1e30


@functools.lru_cache(maxsize=8)
def permutations(k: int) -> np.ndarray:
    """All ``k!`` permutations of ``range(k)`` as an ``(k!, k)`` int64 array."""
    return np.array(list(itertools.permutations(range(k))), dtype=np.int64).reshape(-1, k)


@functools.lru_cache(maxsize=8)
def _selector(k: int) -> np.ndarray:
    perms = permutations(k)
    sel = np.zeros((k * k, len(perms)))
    sel[np.arange(k)[None, :] * k + perms, np.arange(len(perms))[:, None]] = 1.0
    return sel


def pad_costs(cost: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Pads ``(P, k, k)`` costs with ``rows[p] x cols[p]`` real entries for the solver.

    Args:
        cost: ``(P, k, k)`` costs; entries outside the real block are ignored.
        rows: ``(P,)`` real rows per problem (1..k).
        cols: ``(P,)`` real columns per problem (1..k).

    Returns:
        ``(P, k, k)`` float64 costs whose optimum over permutations is the rectangular optimum.
    """
    cost = np.asarray(cost, dtype=np.float64)
    k = cost.shape[-1]
    r = np.arange(k)
    real_r = r[None, :, None] < rows[:, None, None]
    real_c = r[None, None, :] < cols[:, None, None]
    rows_smaller = (rows <= cols)[:, None, None]
    out = np.where(real_r & real_c, cost, 0.0)
    forbidden = (real_r & ~real_c & rows_smaller) | (~real_r & real_c & ~rows_smaller)
    return np.where(forbidden, _PENALTY, out)


def batched_min_assignment(
    cost: np.ndarray,
    rows: np.ndarray | None = None,
    cols: np.ndarray | None = None,
    chunk: int = 1 << 16,
) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-cost matchings of ``P`` small problems, vectorised.

    Args:
        cost: ``(P, k, k)`` costs; for ``k > MAX_ENUMERATED`` the problems are handed to
            scipy one by one (correct, but a Python loop).
        rows: ``(P,)`` real rows per problem (default ``k``); the real block is the top-left
            ``rows x cols`` corner.
        cols: ``(P,)`` real columns per problem (default ``k``).
        chunk: Problems per matrix product (memory: ``chunk * k!`` float64).

    Returns:
        ``(value (P,) float64, match (P, k) int64)``: the optimal total cost over the
        ``min(rows, cols)`` matched pairs, and for every real row the column it is matched to
        (-1 for unmatched or padding rows).
    """
    cost = np.asarray(cost, dtype=np.float64)
    if cost.ndim != 3 or cost.shape[1] != cost.shape[2]:
        raise ValueError(f"cost must be (P, k, k), got {cost.shape}")
    n, k = cost.shape[0], cost.shape[1]
    rows = np.full(n, k, dtype=np.int64) if rows is None else np.asarray(rows, dtype=np.int64)
    cols = np.full(n, k, dtype=np.int64) if cols is None else np.asarray(cols, dtype=np.int64)
    if ((rows < 1) | (rows > k) | (cols < 1) | (cols > k)).any():
        raise ValueError("rows and cols must lie in [1, k]")
    if k > MAX_ENUMERATED:
        return _one_by_one(cost, rows, cols)
    perms, sel = permutations(k), _selector(k)
    value = np.empty(n)
    match = np.full((n, k), -1, dtype=np.int64)
    r = np.arange(k)
    for s in range(0, n, chunk):
        padded = pad_costs(cost[s : s + chunk], rows[s : s + chunk], cols[s : s + chunk])
        best = perms[(padded.reshape(len(padded), -1) @ sel).argmin(1)]
        real = (r[None, :] < rows[s : s + chunk, None]) & (best < cols[s : s + chunk, None])
        taken = np.take_along_axis(cost[s : s + chunk], best[:, :, None], 2)[:, :, 0]
        value[s : s + chunk] = np.where(real, taken, 0.0).sum(1)
        match[s : s + chunk] = np.where(real, best, -1)
    return value, match


def _one_by_one(
    cost: np.ndarray, rows: np.ndarray, cols: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    from scipy.optimize import linear_sum_assignment

    value = np.empty(len(cost))
    match = np.full(cost.shape[:2], -1, dtype=np.int64)
    for p, (c, a, b) in enumerate(zip(cost, rows, cols, strict=True)):
        r, q = linear_sum_assignment(c[:a, :b])
        value[p] = c[r, q].sum()
        match[p, r] = q
    return value, match
