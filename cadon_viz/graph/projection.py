"""DON+Hard's projection net: frame features -> class embedding, trained on graph triplets.

Each training step draws ``batch_size`` anchor sequences uniformly; a positive sequence per
anchor, which is the anchor's own sequence with probability ``own_positive`` (another frame of
it: the view changes, the object does not) and otherwise the end of a graph walk (likely
similar), as RWS does both; a negative sequence from the walker's dissimilar draw with its loss
weight ``c`` (the confidence for the complement draw, 1 for the confidence draw, which already
drew in proportion to it); then one random frame of each. The loss is the weighted triplet
loss ``ReLU(||A - P|| - ||A - N|| + c M)``: a negative the graph is unsure about asks for
little separation. Node embeddings are the (re-normalised)
mean of the frame embeddings of each sequence; K-means of those gives DON+Hard's classes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import nn

from cadon_viz.graph.walks import GraphWalker

if TYPE_CHECKING:
    from cadon_viz.graph.store import SimilarityGraph


class ProjectionNet(nn.Module):
    """Two fully connected layers with a ReLU between them.

    Inputs are standardised with the stored ``mean`` / ``scale`` buffers (fitted by
    :func:`train_projection`); outputs are L2-normalised when ``normalize`` so that the
    triplet margin is on a fixed scale.

    Args:
        in_dim: Feature dimension.
        hidden: Hidden width.
        out_dim: Embedding dimension.
        normalize: L2-normalise the outputs.
    """

    def __init__(self, in_dim: int, hidden: int = 128, out_dim: int = 32, normalize: bool = True):
        super().__init__()
        self.fc1 = nn.Linear(in_dim, hidden)
        self.fc2 = nn.Linear(hidden, out_dim)
        self.normalize = normalize
        self.register_buffer("mean", torch.zeros(in_dim))
        self.register_buffer("scale", torch.ones(in_dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.fc2(torch.relu(self.fc1((x - self.mean) / self.scale)))
        return nn.functional.normalize(y, dim=-1) if self.normalize else y


def triplet_loss(
    anchor: torch.Tensor,
    positive: torch.Tensor,
    negative: torch.Tensor,
    confidence: torch.Tensor | float,
    margin: float = 0.5,
    reduction: str = "mean",
) -> torch.Tensor:
    """Confidence-scaled triplet loss ``ReLU(||A - P|| - ||A - N|| + c M)``.

    Args:
        anchor: ``(B, D)`` embeddings.
        positive: ``(B, D)``.
        negative: ``(B, D)``.
        confidence: ``(B,)`` or scalar c in [0, 1].
        margin: M.
        reduction: ``"mean"``, ``"sum"`` or ``"none"``.

    Returns:
        The reduced loss (``(B,)`` for ``"none"``).
    """
    d_pos = torch.linalg.vector_norm(anchor - positive, dim=-1)
    d_neg = torch.linalg.vector_norm(anchor - negative, dim=-1)
    c = torch.as_tensor(confidence, dtype=anchor.dtype)
    loss = torch.relu(d_pos - d_neg + c * margin)
    if reduction == "mean":
        return loss.mean()
    if reduction == "sum":
        return loss.sum()
    if reduction == "none":
        return loss
    raise ValueError(f"unknown reduction {reduction!r}")


@dataclass(frozen=True, eq=False)
class ProjectionResult:
    """A trained projection net and its embeddings.

    Attributes:
        net: The trained :class:`ProjectionNet` (eval mode).
        node_embeddings: ``(n, D)`` float32 per-sequence embeddings.
        frame_embeddings: ``(N, D)`` float32 per-frame embeddings.
        losses: ``(steps,)`` training loss per step.
    """

    net: ProjectionNet
    node_embeddings: np.ndarray
    frame_embeddings: np.ndarray
    losses: np.ndarray


def _embed(net: ProjectionNet, x: torch.Tensor, chunk: int = 8192) -> torch.Tensor:
    with torch.no_grad():
        return torch.cat([net(x[s : s + chunk]) for s in range(0, len(x), chunk)])


def train_projection(
    features: np.ndarray,
    graph: SimilarityGraph | GraphWalker,
    frame_sequence: np.ndarray | None = None,
    steps: int = 500,
    seed: int = 0,
    batch_size: int = 64,
    lr: float = 1e-3,
    margin: float = 0.5,
    hidden: int = 128,
    out_dim: int = 32,
    walk_length: int | None = None,
    threads: int | None = 1,
    own_positive: float = 0.5,
) -> ProjectionResult:
    """Trains a :class:`ProjectionNet` on graph triplets (see the module docstring).

    Args:
        features: ``(N, F)`` per-frame features, or ``(n, F)`` one feature per node.
        graph: The similarity graph (or a ready walker on it).
        frame_sequence: ``(N,)`` node of every frame; ``None`` means one row per node. With a
            graph and no ``frame_sequence``, per-frame features use ``graph.frame_sequence``
            when the row counts match.
        steps: Optimiser steps.
        seed: Seeds the weights and every draw.
        batch_size: Triplets per step.
        lr: Adam learning rate.
        margin: Triplet margin M.
        hidden: Hidden width.
        out_dim: Embedding dimension.
        walk_length: Steps of the positive walk (ignored for a given walker; default the
            graph's configured length).
        threads: Torch intra-op threads while training (restored afterwards); the net is so
            small that one thread is fastest, many times so on a busy machine. ``None``
            keeps the current setting.
        own_positive: Probability that a triplet's positive is the anchor's own sequence.

    Returns:
        The net and its node and frame embeddings.
    """
    previous = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        return _train(features, graph, frame_sequence, steps, seed, batch_size, lr, margin,
                      hidden, out_dim, walk_length, own_positive)
    finally:
        torch.set_num_threads(previous)


def _train(
    features, graph, frame_sequence, steps, seed, batch_size, lr, margin, hidden, out_dim,
    walk_length, own_positive,
) -> ProjectionResult:
    walker = graph if isinstance(graph, GraphWalker) else graph.walker(length=walk_length)
    x = torch.from_numpy(np.ascontiguousarray(features, dtype=np.float32))
    n = walker.n
    if frame_sequence is None:
        if not isinstance(graph, GraphWalker) and len(x) == len(graph.frame_sequence) != n:
            frame_sequence = graph.frame_sequence
        else:
            frame_sequence = np.arange(len(x))
    seq = np.asarray(frame_sequence, dtype=np.int64)
    if seq.shape != (len(x),) or len(x) == 0:
        raise ValueError(f"{len(x)} feature rows for frame_sequence of shape {seq.shape}")
    sizes = np.bincount(seq, minlength=n)
    if len(sizes) != n or (sizes == 0).any():
        raise ValueError(f"every one of the {n} graph nodes needs at least one feature row")
    order = np.argsort(seq, kind="stable")
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    rng = np.random.default_rng(seed)

    def frames_of(nodes: np.ndarray) -> torch.Tensor:
        pick = starts[nodes] + (rng.random(len(nodes)) * sizes[nodes]).astype(np.int64)
        return x[torch.from_numpy(order[pick])]

    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        net = ProjectionNet(x.shape[1], hidden, out_dim)
    net.mean.copy_(x.mean(0))
    net.scale.copy_(x.std(0).clamp_min(1e-6) if len(x) > 1 else torch.ones(x.shape[1]))
    optimiser = torch.optim.Adam(net.parameters(), lr=lr)
    losses = np.empty(steps)
    net.train()
    for step in range(steps):
        anchors = rng.integers(0, n, size=batch_size)
        own = rng.random(batch_size) < own_positive
        positives = np.where(own, anchors, walker.similar_many(anchors, rng))
        negatives = walker.dissimilar_many(anchors, rng)
        c = torch.from_numpy(walker.negative_weight(anchors, negatives).astype(np.float32))
        a, p, q = (net(frames_of(nodes)) for nodes in (anchors, positives, negatives))
        loss = triplet_loss(a, p, q, c, margin)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        losses[step] = float(loss.detach())
    net.eval()
    frame_emb = _embed(net, x)
    node_emb = torch.zeros((n, frame_emb.shape[1])).index_add_(0, torch.from_numpy(seq), frame_emb)
    node_emb = node_emb / torch.from_numpy(sizes).to(node_emb.dtype)[:, None]
    if net.normalize:
        node_emb = nn.functional.normalize(node_emb, dim=-1)
    return ProjectionResult(net, node_emb.numpy(), frame_emb.numpy(), losses)
