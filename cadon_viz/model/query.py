"""Query-time consistency: best-match rules that look beyond one descriptor.

The paper's query takes the target pixel nearest the query descriptor (``best_match`` in
``model/infer.py``; it stays the reported figure). Two alternatives, as pure tensor
functions on cached ``(D, H, W)`` descriptor images:

* :func:`cycle_consistent_match`: of the ``k`` target pixels nearest the query, the one
  whose own best match back in the source image lands nearest the query pixel (a mutual
  nearest neighbour when that distance is 0); ``k = 1`` is the plain best match.
* :func:`patch_match`: the target pixel whose ``(2r+1)^2`` patch of descriptors (every
  ``step`` pixels) is nearest the query's patch in summed squared distance.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from cadon_viz.model.infer import squared_distance_image


def _uv(flat: torch.Tensor, width: int) -> torch.Tensor:
    return torch.stack([flat % width, flat // width], dim=-1)


def nearest_pixels(query: torch.Tensor, target: torch.Tensor, k: int) -> torch.Tensor:
    """``long (k, 2)`` pixels ``(u, v)`` of ``target (D, H, W)`` nearest the ``(D,)`` query,
    nearest first."""
    dist = squared_distance_image(query, target).reshape(-1)
    k = min(k, dist.numel())
    return _uv(torch.topk(dist, k, largest=False).indices, target.shape[-1])


def cycle_consistent_match(source: torch.Tensor, uv: tuple[int, int], target: torch.Tensor,
                           k: int = 8) -> tuple[tuple[int, int], float]:
    """Among the ``k`` nearest target pixels, the one whose reverse best match in ``source``
    lies nearest ``uv``; ties go to the nearer descriptor.

    Args:
        source: ``(D, H, W)`` descriptors of the query image.
        uv: Query pixel ``(u, v)`` in the source image.
        target: ``(D, H', W')`` descriptors of the target image.
        k: Candidates tried (1: the plain best match).

    Returns:
        The chosen pixel and its cycle error in source pixels (0: a mutual nearest neighbour).
    """
    u, v = uv
    candidates = nearest_pixels(source[:, v, u], target, k)
    descriptors = target[:, candidates[:, 1], candidates[:, 0]].T.float()  # (k, D)
    flat = source.reshape(source.shape[0], -1).float()  # (D, N)
    squared = ((descriptors**2).sum(1, keepdim=True) - 2 * descriptors @ flat
               + (flat**2).sum(0, keepdim=True))
    back = _uv(torch.argmin(squared, dim=1), source.shape[-1])
    cycle = (back.float() - torch.tensor([u, v], dtype=torch.float32)).norm(dim=-1)
    best = int(torch.argmin(cycle))  # argmin takes the first, i.e. the nearest descriptor
    chosen = candidates[best]
    return (int(chosen[0]), int(chosen[1])), float(cycle[best])


def patch_distance_image(source: torch.Tensor, uv: tuple[int, int], target: torch.Tensor,
                         radius: int = 1, step: int = 1) -> torch.Tensor:
    """``(H', W')`` summed squared distance between the query's descriptor patch and the
    patch around every target pixel (edges replicated).

    Args:
        source: ``(D, H, W)`` query image descriptors.
        uv: Query pixel.
        target: ``(D, H', W')`` target descriptors.
        radius: Patch half-size in samples.
        step: Pixels between patch samples.
    """
    u, v = uv
    reach = radius * step
    padded_source = F.pad(source[None].float(), (reach,) * 4, mode="replicate")[0]
    offsets = torch.arange(-radius, radius + 1) * step
    rows, cols = v + reach + offsets, u + reach + offsets
    patch = padded_source[:, rows][:, :, cols]  # (D, 2r+1, 2r+1)
    padded = F.pad(target[None].float(), (reach,) * 4, mode="replicate")
    cross = F.conv2d(padded, patch[None], dilation=step)[0, 0]
    norms = F.conv2d((padded**2).sum(1, keepdim=True),
                     torch.ones(1, 1, 2 * radius + 1, 2 * radius + 1), dilation=step)[0, 0]
    return (norms - 2 * cross + (patch**2).sum()).clamp_min(0)


def patch_match(source: torch.Tensor, uv: tuple[int, int], target: torch.Tensor,
                radius: int = 1, step: int = 1) -> tuple[tuple[int, int], float]:
    """The target pixel of least :func:`patch_distance_image`, and its patch distance."""
    dist = patch_distance_image(source, uv, target, radius, step)
    flat = int(torch.argmin(dist))
    width = dist.shape[1]
    return (flat % width, flat // width), float(dist.reshape(-1)[flat].sqrt())
