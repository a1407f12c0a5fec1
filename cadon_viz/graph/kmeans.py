"""Vectorised K-means for the similarity graph: many small local problems at once, one big
global problem approximated by a subsample.

Both solvers are Lloyd's algorithm in torch float32 with k-means++ seeding, deterministic for
a seed (a ``torch.Generator`` drives every random choice, and the work is split into chunks in
a fixed order). Squared distances are never formed in full: the argmin over centres only needs
``||c||^2 - 2 x.c``, one matrix product per chunk.

Local K-means (one problem per training sequence, ``k`` = N_l = 5) groups the sequences by
length, pads each chunk to its longest sequence and runs the chunk's problems together with
batched matrix products. A sequence with at most ``k`` frames gets its frames as centroids
(the exact optimum).

Global K-means (all frames, ``k`` = N_g = 300) is the expensive part: 100,000 x 2048 frames
against 300 centres costs about 1.2e11 flops per Lloyd pass. The approximation used here:
k-means++ seeding and ``sample_iters`` Lloyd iterations on a uniform random subsample of
``sample_factor * k`` frames, then ``full_iters`` Lloyd updates over all frames, then one final
assignment pass so that the returned labels are exactly the nearest final centroid. With the
defaults that is three passes over the full data instead of the dozens a converged Lloyd run
would take.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable

import numpy as np
import torch

Progress = Callable[[str, int, int], None]
"""Progress callback ``(stage, done, total)``; the maths stays free of any I/O."""


@contextlib.contextmanager
def single_thread():
    """Runs torch ops on one intra-op thread, then restores the previous setting.

    Used for loops of many small sequential ops (k-means++ seeding), where thread
    synchronisation costs more than it gains, by a factor of ten or more on a busy machine.
    """
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def _generator(seed: int) -> torch.Generator:
    gen = torch.Generator()
    gen.manual_seed(int(seed))
    return gen


def _sample_rows(
    weights: torch.Tensor, valid: torch.Tensor, gen: torch.Generator, count: int = 1
) -> torch.Tensor:
    """``(B, count)`` indices per row, drawn with replacement proportionally to ``weights``
    (uniformly over the valid entries where a row's weights are all zero)."""
    weights = torch.where(valid, weights.clamp_min(0), torch.zeros_like(weights))
    dead = weights.sum(1) <= 0
    if dead.any():
        weights = torch.where(dead[:, None], valid.to(weights.dtype), weights)
    return torch.multinomial(weights.double(), count, replacement=True, generator=gen)


def batched_kmeans_pp(
    x: torch.Tensor,
    valid: torch.Tensor,
    k: int,
    gen: torch.Generator,
    candidates: int | None = None,
    sketch_dim: int = 64,
) -> torch.Tensor:
    """Greedy k-means++ seeding of ``B`` independent problems at once.

    Each new centre is the best (lowest total squared distance) of ``candidates`` points
    drawn proportionally to the squared distance to the nearest centre so far, as in
    scikit-learn's default; the candidates' distances are one batched matrix product.

    Seeding is sequential in ``k`` and each step reads every point once, so for large ``k``
    it would be memory-bound; when ``k * candidates > 2 * sketch_dim`` and ``F >
    sketch_dim`` the distances used for seeding are therefore measured on a Gaussian random
    projection of the points to ``sketch_dim`` dimensions (Johnson-Lindenstrauss: relative
    distance errors of order ``1 / sqrt(sketch_dim)``, harmless for a seeding heuristic).
    The returned centres are the chosen points in the full space.

    Args:
        x: ``(B, L, F)`` points, padded.
        valid: ``(B, L)`` bool, True for real points; every row needs at least ``k`` of them.
        k: Centres per problem.
        gen: Random generator.
        candidates: Draws per new centre (default ``2 + floor(log k)``).
        sketch_dim: Dimension of the seeding projection for large ``k``.

    Returns:
        ``(B, k, F)`` initial centres, each a point of its problem.
    """
    with single_thread():
        return _kmeans_pp(x, valid, k, gen, candidates or 2 + int(np.log(k)), sketch_dim)


def _kmeans_pp(
    x: torch.Tensor, valid: torch.Tensor, k: int, gen: torch.Generator, n_cand: int,
    sketch_dim: int,
) -> torch.Tensor:
    full = x
    if k * n_cand > 2 * sketch_dim and x.shape[-1] > sketch_dim:
        proj = torch.randn((x.shape[-1], sketch_dim), generator=gen) / np.sqrt(sketch_dim)
        x = torch.matmul(x, proj)
    b = torch.arange(x.shape[0])
    sq = torch.linalg.vector_norm(x, dim=-1).square()
    first = _sample_rows(torch.ones_like(sq), valid, gen)[:, 0]
    picked = [first]
    chosen = torch.zeros_like(valid)
    chosen[b, first] = True
    c = x[b, first]
    nearest = (sq - 2 * torch.einsum("blf,bf->bl", x, c) + (c * c).sum(-1, keepdim=True))
    nearest = torch.where(valid, nearest.clamp_min(0), torch.zeros_like(nearest))
    for _ in range(1, k):
        free = valid & ~chosen
        picks = _sample_rows(nearest, free, gen, n_cand)
        cand = x[b[:, None], picks]  # (B, C, F)
        d = torch.baddbmm(sq[:, None, :] + (cand * cand).sum(-1)[..., None], cand,
                          x.transpose(1, 2), alpha=-2)
        trial = torch.minimum(nearest[:, None, :], d.clamp_min(0)) * valid[:, None, :]
        best = trial.sum(-1).argmin(1)
        pick = picks[b, best]
        nearest = trial[b, best]
        chosen[b, pick] = True
        picked.append(pick)
    return full[b[:, None], torch.stack(picked, 1)]


def batched_lloyd(
    x: torch.Tensor, valid: torch.Tensor, centres: torch.Tensor, iters: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Lloyd iterations for ``B`` independent problems; empty clusters keep their centre.

    Args:
        x: ``(B, L, F)`` points, padded.
        valid: ``(B, L)`` bool mask of real points.
        centres: ``(B, k, F)`` initial centres.
        iters: Maximum number of iterations (stops early once no label changes).

    Returns:
        ``(centres (B, k, F), labels (B, L))``; labels of padded points are meaningless.
    """
    k = centres.shape[1]
    w = valid.to(x.dtype)
    labels = torch.full(valid.shape, -1, dtype=torch.long)
    for _ in range(max(1, iters)):
        score = (centres * centres).sum(-1)[:, None, :] - 2 * torch.bmm(x, centres.transpose(1, 2))
        new = score.argmin(-1)
        if torch.equal(new[valid], labels[valid]):
            break
        labels = new
        one_hot = torch.nn.functional.one_hot(labels, k).to(x.dtype) * w[..., None]
        counts = one_hot.sum(1)
        sums = torch.bmm(one_hot.transpose(1, 2), x)
        mean = sums / counts.clamp_min(1)[..., None]
        centres = torch.where(counts[..., None] > 0, mean, centres)
    return centres, labels


def local_kmeans(
    features: np.ndarray,
    sequence: np.ndarray,
    n_nodes: int,
    k: int = 5,
    iters: int = 20,
    seed: int = 0,
    chunk_elems: int = 1 << 25,
    progress: Progress | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """K-means with ``min(k, frames)`` clusters inside every sequence.

    Args:
        features: ``(N, F)`` float32 frame features.
        sequence: ``(N,)`` node id in ``[0, n_nodes)`` of every frame.
        n_nodes: Number of sequences; each must own at least one frame.
        k: Clusters per sequence (N_l).
        iters: Maximum Lloyd iterations.
        seed: Seed of the k-means++ draws.
        chunk_elems: Upper bound on ``B * L * F`` of one padded chunk (memory knob).
        progress: Optional callback.

    Returns:
        ``(centroids (n_nodes, k, F) float32 zero-padded, counts (n_nodes,) int64)``;
        node ``i`` has ``counts[i] = min(k, frames of i)`` valid centroids.
    """
    x_all = torch.from_numpy(np.ascontiguousarray(features, dtype=np.float32))
    order = np.argsort(sequence, kind="stable")
    sizes = np.bincount(sequence, minlength=n_nodes)
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    dim = x_all.shape[1]
    centroids = torch.zeros((n_nodes, k, dim), dtype=torch.float32)
    counts = np.minimum(sizes, k).astype(np.int64)
    for i in np.flatnonzero(sizes <= k):  # exact: every frame is its own centroid
        centroids[i, : sizes[i]] = x_all[order[starts[i] : starts[i] + sizes[i]]]
    big = np.flatnonzero(sizes > k)
    big = big[np.argsort(sizes[big], kind="stable")]  # similar lengths share a chunk
    gen = _generator(seed)
    done = 0
    while done < len(big):
        take = 1
        while done + take < len(big) and (take + 1) * sizes[big[done + take]] * dim <= chunk_elems:
            take += 1
        nodes = big[done : done + take]
        longest = int(sizes[nodes].max())
        offs = np.arange(longest)
        valid_np = offs[None, :] < sizes[nodes][:, None]
        idx = order[np.minimum(starts[nodes][:, None] + offs[None, :], len(order) - 1)]
        valid = torch.from_numpy(valid_np)
        x = x_all[torch.from_numpy(idx)]
        x[~valid] = 0
        init = batched_kmeans_pp(x, valid, k, gen)
        centroids[torch.from_numpy(nodes)] = batched_lloyd(x, valid, init, iters)[0]
        done += take
        if progress is not None:
            progress("local k-means", done, len(big))
    return centroids.numpy(), counts


def _assign(
    x: torch.Tensor, centres: torch.Tensor, chunk: int, sums: torch.Tensor | None = None
) -> tuple[torch.Tensor, torch.Tensor]:
    """Nearest centre of every row of ``x``; accumulates per-centre sums when asked."""
    c_sq = (centres * centres).sum(1)
    labels = torch.empty(x.shape[0], dtype=torch.long)
    for s in range(0, x.shape[0], chunk):
        xc = x[s : s + chunk]
        lab = torch.addmm(c_sq, xc, centres.T, alpha=-2).argmin(1)
        labels[s : s + chunk] = lab
        if sums is not None:
            sums.index_add_(0, lab, xc)
    counts = torch.bincount(labels, minlength=centres.shape[0])
    return labels, counts


def global_kmeans(
    features: np.ndarray,
    k: int = 300,
    seed: int = 0,
    sample_factor: int = 16,
    sample_iters: int = 20,
    full_iters: int = 1,
    chunk: int = 16384,
    progress: Progress | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Approximate K-means over all frames (see the module docstring for the approximation).

    Args:
        features: ``(N, F)`` float32 frame features.
        k: Number of clusters (N_g); capped at ``N``.
        seed: Seed of the subsample and the k-means++ draws.
        sample_factor: The subsample holds ``min(N, sample_factor * k)`` frames.
        sample_iters: Lloyd iterations on the subsample.
        full_iters: Lloyd updates over all frames afterwards.
        chunk: Frames per matrix product in the full passes (memory knob).
        progress: Optional callback.

    Returns:
        ``(centres (k', F) float32, labels (N,) int64)`` with ``k' = min(k, N)``, every label
        the index of its frame's nearest centre.
    """
    x = torch.from_numpy(np.ascontiguousarray(features, dtype=np.float32))
    n = x.shape[0]
    k = min(int(k), n)
    gen = _generator(seed)
    size = min(n, max(k, sample_factor * k))
    sub = x[torch.randperm(n, generator=gen)[:size]] if size < n else x
    valid = torch.ones((1, sub.shape[0]), dtype=torch.bool)
    centres = batched_kmeans_pp(sub[None], valid, k, gen)
    centres = batched_lloyd(sub[None], valid, centres, sample_iters)[0][0]
    total = full_iters + 1
    if progress is not None:
        progress("global k-means", 0, total)
    for it in range(full_iters):
        sums = torch.zeros_like(centres)
        _, counts = _assign(x, centres, chunk, sums)
        mean = sums / counts.clamp_min(1)[:, None].to(sums.dtype)
        centres = torch.where(counts[:, None] > 0, mean, centres)
        if progress is not None:
            progress("global k-means", it + 1, total)
    labels, _ = _assign(x, centres, chunk)
    if progress is not None:
        progress("global k-means", total, total)
    return centres.numpy(), labels.numpy()
