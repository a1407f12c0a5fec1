"""Query-time maths: the pure tensor functions a click runs on cached descriptor images.

Nothing here touches the network or the disk. The paper's query takes the target pixel
nearest the query descriptor (:func:`best_match`; it stays the reported figure), and a click
in the browser also paints :func:`distance_heatmap` and finds the matched pixel's world point
(:func:`pixel_to_world`, the grasp point). Two alternatives to the plain best match, on
``(D, H, W)`` descriptor images:

* :func:`cycle_consistent_match`: of the ``k`` target pixels nearest the query, the one
  whose own best match back in the source image lands nearest the query pixel (a mutual
  nearest neighbour when that distance is 0); ``k = 1`` is the plain best match.
* :func:`patch_match`: the target pixel whose ``(2r+1)^2`` patch of descriptors (every
  ``step`` pixels) is nearest the query's patch in summed squared distance.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from cadon_viz.geometry import backproject, transform_points, valid_depth


def squared_distance_image(query: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """``(H, W)`` squared distance from a ``(D,)`` query to every pixel of ``(D, H, W)``.

    Accumulates one channel at a time in place: no ``(D, H, W)`` temporary. On the CPU
    the loop runs in numpy, about 2.5x faster than the same torch ops for one query.
    """
    if target.device.type == "cpu":
        q = query.detach().to("cpu", torch.float32).numpy()
        acc_np = np.zeros(target.shape[1:], dtype=np.float32)
        tmp = np.empty_like(acc_np)
        for d in range(target.shape[0]):
            np.subtract(target[d].detach().float().numpy(), q[d], out=tmp)
            np.multiply(tmp, tmp, out=tmp)
            acc_np += tmp
        return torch.from_numpy(acc_np)
    query = query.to(target.device, torch.float32)
    acc = torch.zeros(target.shape[1:], device=target.device, dtype=torch.float32)
    for d in range(target.shape[0]):
        diff = target[d].float() - query[d]
        acc.addcmul_(diff, diff)
    return acc


def distance_image(query: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """``(H, W)`` Euclidean distance from a ``(D,)`` query to every pixel of ``(D, H, W)``."""
    return squared_distance_image(query, target).sqrt_()


def best_match(
    query: torch.Tensor, target: torch.Tensor, mask: torch.Tensor | None = None
) -> tuple[tuple[int, int], float]:
    """The target pixel whose descriptor is nearest the query.

    Args:
        query: ``(D,)`` descriptor.
        target: ``(D, H, W)`` descriptor image.
        mask: Optional ``bool (H, W)``: search only there.

    Returns:
        ``((u, v), distance)``; distance is ``inf`` (pixel (-1, -1)) if the mask is empty.
    """
    dist = squared_distance_image(query, target)
    if mask is not None:
        dist.masked_fill_(~torch.as_tensor(mask, device=dist.device).bool(), float("inf"))
    flat = int(np.argmin(dist.numpy())) if dist.device.type == "cpu" else int(torch.argmin(dist))
    width = dist.shape[1]
    best = float(dist.view(-1)[flat])
    if not np.isfinite(best):
        return (-1, -1), float("inf")
    return (flat % width, flat // width), float(np.sqrt(best))


def distance_heatmap(query: torch.Tensor, target: torch.Tensor, kernel: float = 0.25):
    """``exp(-d / kernel)`` per pixel: 1 at identical descriptors, toward 0 far away."""
    return torch.exp(-distance_image(query, target) / kernel)


def descriptor_at(descriptors: torch.Tensor, uv: tuple[int, int]) -> torch.Tensor:
    """The ``(D,)`` descriptor at pixel ``(u, v)`` of a ``(D, H, W)`` image."""
    u, v = int(uv[0]), int(uv[1])
    _, height, width = descriptors.shape
    if not (0 <= u < width and 0 <= v < height):
        raise ValueError(f"pixel {(u, v)} lies outside the {width}x{height} image")
    return descriptors[:, v, u]


def pixel_to_world(
    uv: tuple[float, float], depth: np.ndarray, K: np.ndarray, T_world_camera: np.ndarray
) -> np.ndarray | None:
    """The world point seen at a pixel (the grasp point), or None without depth there.

    Args:
        uv: Pixel ``(u, v)``.
        depth: ``(H, W)`` depth in metres.
        K: 3x3 intrinsics.
        T_world_camera: 4x4 camera-to-world pose.
    """
    height, width = depth.shape
    col, row = int(round(uv[0])), int(round(uv[1]))
    if not (0 <= col < width and 0 <= row < height):
        return None
    z = np.asarray([depth[row, col]], dtype=np.float64)
    if not valid_depth(z).all():
        return None
    point = backproject(np.asarray([[uv[0], uv[1]]], np.float64), z, np.asarray(K, np.float64))
    return transform_points(np.asarray(T_world_camera, np.float64), point)[0]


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
