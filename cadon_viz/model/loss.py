"""Pixelwise contrastive losses, as small pure functions.

The Dense Object Nets loss is a sum of terms, each over a set of pixel pairs:

* matches: ``L_match = mean ||d_a - d_b||^2``;
* non-matches: ``L_nonmatch = sum max(0, M - ||d_a - d_b||)^2 / n_hard``, with
  ``n_hard`` the number of non-matches whose hinge is non-zero (or, with
  ``normalise="all"``, divided by the number of pairs instead, so the term fades as
  its pairs satisfy the margin).

A :class:`PairTerm` names pixels in a batch of descriptor images (any two
images, so class-aware variants can push apart descriptors of different
objects) and may carry a per-pair weight (a confidence ``c`` in ``[0, 1]``).

``LossConfig(match="softmax")`` replaces the L2 match term by the pixelwise distributional
loss: for each match, a softmax over every cell of B's descriptor image at the network's
stride (8) of ``-||d_a - d||^2 / temperature``, and the cross-entropy of the cell that holds
the true match. It pulls the match together and pushes the rest of the image away at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch
import torch.nn.functional as F

Normalise = Literal["hard", "all"]
DEFAULT_MARGIN = 0.5
SOFTMAX_STRIDE = 8
_EPS = 1e-12


@dataclass(frozen=True)
class LossConfig:
    """Which match loss a run trains with.

    Attributes:
        match: ``l2`` (the paper's ``mean ||d_a - d_b||^2``) or ``softmax`` (the pixelwise
            distributional loss over the target image at stride 8).
        temperature: Softmax temperature of ``softmax``.
    """

    match: Literal["l2", "softmax"] = "l2"
    temperature: float = 1.0

    def __post_init__(self) -> None:
        if self.match not in ("l2", "softmax"):
            raise ValueError(f"--loss.match must be l2 or softmax, got {self.match!r}")
        if not self.temperature > 0:
            raise ValueError(f"--loss.temperature must be positive, got {self.temperature}")


def descriptor_distance(d_a: torch.Tensor, d_b: torch.Tensor) -> torch.Tensor:
    """Euclidean distances ``(N,)`` between rows of ``(N, D)`` descriptors.

    The gradient stays finite for identical descriptors.
    """
    return torch.sqrt(((d_a - d_b) ** 2).sum(-1) + _EPS)


def match_loss(d_a: torch.Tensor, d_b: torch.Tensor, weight: torch.Tensor | None = None):
    """``mean ||d_a - d_b||^2`` over matches (weighted mean with ``weight``); 0 for none.

    Args:
        d_a: ``(N, D)`` descriptors in image A.
        d_b: ``(N, D)`` descriptors of the matching pixels in image B.
        weight: Optional ``(N,)`` non-negative weight per match.
    """
    squared = ((d_a - d_b) ** 2).sum(-1)
    if squared.numel() == 0:
        return squared.sum()
    if weight is None:
        return squared.mean()
    return (weight * squared).sum() / weight.sum().clamp_min(_EPS)


def hinge(distance: torch.Tensor, margin: float = DEFAULT_MARGIN) -> torch.Tensor:
    """``max(0, margin - distance)`` elementwise."""
    return torch.clamp(margin - distance, min=0.0)


def nonmatch_loss(
    d_a: torch.Tensor,
    d_b: torch.Tensor,
    margin: float = DEFAULT_MARGIN,
    weight: torch.Tensor | None = None,
    normalise: Normalise = "hard",
) -> torch.Tensor:
    """Hinge loss on non-matches, normalised by the number of hard non-matches.

    ``sum w * max(0, M - ||d_a - d_b||)^2 / #{hinge > 0}``; with ``weight``
    (a confidence ``c`` per pair) each pair's contribution is scaled by it and
    pairs of zero weight do not count as hard. Returns 0 when nothing is hard.

    Args:
        d_a: ``(N, D)`` descriptors of the first pixels (any image).
        d_b: ``(N, D)`` descriptors of the second pixels (any image).
        margin: Hinge margin ``M``.
        weight: Optional ``(N,)`` weight per pair.
        normalise: ``hard`` divides by the hard pairs (the paper's), ``all`` by every pair
            of non-zero weight, so the loss shrinks as more pairs clear the margin.
    """
    h = hinge(descriptor_distance(d_a, d_b), margin)
    squared = h**2
    counted = h > 0 if normalise == "hard" else torch.ones_like(h, dtype=torch.bool)
    if weight is not None:
        squared = weight * squared
        counted = counted & (weight > 0)
    return squared.sum() / counted.sum().clamp_min(1).to(squared.dtype)


def softmax_match_loss(
    d_a: torch.Tensor, descriptors: torch.Tensor, index_b: torch.Tensor, uv_b: torch.Tensor,
    temperature: float = 1.0, stride: int = SOFTMAX_STRIDE,
) -> torch.Tensor:
    """Cross-entropy of the true match's cell under a softmax over all of B's cells.

    Args:
        d_a: ``(N, D)`` descriptors of the match pixels in A.
        descriptors: ``(B, D, H, W)`` the batch's descriptor images.
        index_b: ``(N,)`` image of each match's pixel in B.
        uv_b: ``(N, 2)`` the match's pixel in B.
        temperature: Softmax temperature.
        stride: Cell size in pixels (average-pooled descriptors).

    Returns:
        The mean cross-entropy (0 for no match).
    """
    if d_a.shape[0] == 0:
        return descriptors.sum() * 0.0
    pooled = F.avg_pool2d(descriptors, stride, ceil_mode=True)  # (B, D, h, w)
    _, _, h, w = pooled.shape
    cells = pooled.flatten(2)[index_b.long()]  # (N, D, h*w)
    logits = -((d_a[:, :, None] - cells) ** 2).sum(1) / temperature
    row = torch.div(uv_b[:, 1].round(), stride, rounding_mode="floor").long().clamp(0, h - 1)
    col = torch.div(uv_b[:, 0].round(), stride, rounding_mode="floor").long().clamp(0, w - 1)
    return F.cross_entropy(logits, row * w + col)


def gather_descriptors(
    descriptors: torch.Tensor, image_index: torch.Tensor, uv: torch.Tensor
) -> torch.Tensor:
    """Bilinearly interpolated descriptors at sub-pixel positions.

    Args:
        descriptors: ``(B, D, H, W)`` descriptor images.
        image_index: ``(N,)`` long, which image each point belongs to.
        uv: ``(N, 2)`` pixel coordinates (u = column, v = row; pixel centres are
            integers). Coordinates are clamped to the image.

    Returns:
        ``(N, D)`` descriptors.
    """
    _, dim, height, width = descriptors.shape
    flat = descriptors.permute(0, 2, 3, 1).reshape(-1, dim)
    u = uv[:, 0].clamp(0, width - 1)
    v = uv[:, 1].clamp(0, height - 1)
    u0 = u.floor().clamp(max=width - 2 if width > 1 else 0)
    v0 = v.floor().clamp(max=height - 2 if height > 1 else 0)
    fu = (u - u0).unsqueeze(-1).to(flat.dtype)
    fv = (v - v0).unsqueeze(-1).to(flat.dtype)
    u0, v0 = u0.long(), v0.long()
    u1 = (u0 + 1).clamp(max=width - 1)
    v1 = (v0 + 1).clamp(max=height - 1)
    base = image_index.long() * (height * width)

    def at(vv: torch.Tensor, uu: torch.Tensor) -> torch.Tensor:
        return flat[base + vv * width + uu]

    top = at(v0, u0) * (1 - fu) + at(v0, u1) * fu
    bottom = at(v1, u0) * (1 - fu) + at(v1, u1) * fu
    return top * (1 - fv) + bottom * fv


@dataclass(frozen=True)
class PairTerm:
    """One loss term over pixel pairs of a batch of images.

    Attributes:
        name: Label for logs, e.g. ``match`` or ``nonmatch_background``.
        kind: ``match`` pulls the pairs together, ``nonmatch`` pushes them apart,
            ``softmax`` is the distributional match loss (see :func:`softmax_match_loss`).
        index_a: ``(N,)`` long, image of the first pixel of each pair.
        uv_a: ``(N, 2)`` first pixel.
        index_b: ``(N,)`` long, image of the second pixel.
        uv_b: ``(N, 2)`` second pixel.
        weight: Optional ``(N,)`` per-pair weight (confidence).
        scale: Multiplier of this term in the total loss.
        normalise: What a non-match term divides by (see :func:`nonmatch_loss`).
        margin: This term's hinge margin (None: the run's margin).
        temperature: Softmax temperature of a ``softmax`` term.
    """

    name: str
    kind: Literal["match", "nonmatch", "softmax"]
    index_a: torch.Tensor
    uv_a: torch.Tensor
    index_b: torch.Tensor
    uv_b: torch.Tensor
    weight: torch.Tensor | None = None
    scale: float = 1.0
    normalise: Normalise = "hard"
    margin: float | None = None
    temperature: float = 1.0

    def __len__(self) -> int:
        return int(self.uv_a.shape[0])


def term_loss(
    descriptors: torch.Tensor, term: PairTerm, margin: float = DEFAULT_MARGIN
) -> torch.Tensor:
    """Unscaled loss of one :class:`PairTerm` on ``(B, D, H, W)`` descriptors."""
    d_a = gather_descriptors(descriptors, term.index_a, term.uv_a)
    if term.kind == "softmax":
        return softmax_match_loss(d_a, descriptors, term.index_b, term.uv_b, term.temperature)
    d_b = gather_descriptors(descriptors, term.index_b, term.uv_b)
    if term.kind == "match":
        return match_loss(d_a, d_b, term.weight)
    if term.kind == "nonmatch":
        own = margin if term.margin is None else term.margin
        return nonmatch_loss(d_a, d_b, own, term.weight, term.normalise)
    raise ValueError(f"unknown loss term kind {term.kind!r} (term {term.name!r})")


def total_loss(
    descriptors: torch.Tensor, terms: tuple[PairTerm, ...], margin: float = DEFAULT_MARGIN
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Sum of ``scale * loss`` over terms, plus each unscaled term by name (detached)."""
    parts: dict[str, torch.Tensor] = {}
    total = descriptors.sum() * 0.0  # keeps the graph (and DDP) whole when a term is empty
    for term in terms:
        value = term_loss(descriptors, term, margin)
        parts[term.name] = value.detach()
        total = total + term.scale * value
    return total, parts
