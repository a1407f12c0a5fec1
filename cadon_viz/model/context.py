"""Object context: a query-time search that prefers matches inside the clicked kind of object.

The paper's query takes the single target pixel nearest the query descriptor, whatever the
pixels around it look like; in clutter that pixel often lies on another object. The object
context search also asks whether the match's *neighbourhood* looks like the clicked object:

1. the clicked object's descriptors: a seeded sample of the source image's object pixels
   (:func:`object_descriptors`; the pixels above the table plane of the source's depth, no
   labels);
2. the *likeness* of every target pixel: its squared descriptor distance to the nearest of
   them (:func:`likeness_image`; 0 for a pixel that looks like some part of the object);
3. the *context* of every target pixel: the mean likeness over a square window around it
   (:func:`context_image`), so that a lone pixel that happens to resemble the query, on an
   object that does not resemble the clicked one, scores badly;
4. the match: the pixel of smallest ``squared distance + weight * context``
   (:func:`context_match`).

The context pulls a match towards the middle of an object, so it costs pixel precision
where the target shows one object: it is a setting for clutter frames, as the clutter scale
is (the evaluations and the app apply it there only).

Everything here is pure: descriptor images in, pixels out. ``weight = 0`` is the plain best
match (:func:`cadon_viz.model.query.best_match`), which stays the paper's figure.
"""

from __future__ import annotations

import cv2
import numpy as np
import torch

from cadon_viz.model.context_settings import ObjectContext


def object_descriptors(descriptors: torch.Tensor, mask: np.ndarray, samples: int,
                       seed: int = 0) -> torch.Tensor:
    """``float (N, D)``: up to ``samples`` descriptors of the ``bool (H, W)`` mask's pixels of a
    ``(D, H, W)`` image, drawn without replacement by ``seed`` (all of them when fewer).

    Raises:
        ValueError: when the mask selects no pixel or its shape is not the image's.
    """
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != tuple(descriptors.shape[1:]):
        raise ValueError(f"object mask {mask.shape} does not match the descriptor image "
                         f"{tuple(descriptors.shape[1:])}")
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        raise ValueError("the object mask selects no pixel")
    pick = np.random.default_rng(seed).choice(rows.size, min(samples, rows.size),
                                              replace=False)
    return descriptors[:, rows[pick], cols[pick]].T.float().contiguous()


def clicked_object(descriptors: torch.Tensor, above_table: np.ndarray,
                   context: ObjectContext) -> torch.Tensor:
    """``float (N, D)``: the clicked object's descriptors, a seeded sample of a ``(D, H, W)``
    source image's pixels above its table (``bool (H, W)``; every pixel when none stands
    above it, as when the frame shows no table)."""
    mask = np.asarray(above_table, dtype=bool)
    return object_descriptors(descriptors, mask if mask.any() else np.ones_like(mask),
                              context.samples, context.seed)


def target_context(target: torch.Tensor, objects: torch.Tensor,
                   context: ObjectContext) -> np.ndarray:
    """``float32 (H, W)``: the :func:`context_image` of a ``(D, H, W)`` target for the
    clicked object's ``(N, D)`` descriptors, at the settings' window."""
    radius = context.radius_px(*target.shape[1:])
    return context_image(likeness_image(target, objects), radius)


def likeness_image(target: torch.Tensor, objects: torch.Tensor,
                   chunk: int = 1024) -> np.ndarray:
    """``float32 (H, W)``: each pixel's squared distance to the nearest of ``(N, D)`` object
    descriptors, for a ``(D, H, W)`` target (``chunk`` pixels at a time)."""
    dim, height, width = target.shape
    pixels = target.reshape(dim, -1).T.float()
    objects = objects.to(pixels.device, torch.float32)
    object_sq = objects.pow(2).sum(1)
    out = torch.empty(pixels.shape[0], dtype=torch.float32, device=pixels.device)
    for start in range(0, pixels.shape[0], chunk):
        block = pixels[start:start + chunk]
        sq = block.pow(2).sum(1, keepdim=True) + object_sq[None] - 2 * block @ objects.T
        out[start:start + chunk] = sq.min(1).values.clamp_min_(0)
    return out.reshape(height, width).cpu().numpy()


def context_image(likeness: np.ndarray, radius_px: int) -> np.ndarray:
    """``float32 (H, W)``: the mean likeness over the ``(2 r + 1)^2`` window around each pixel
    (borders reflected)."""
    size = 2 * int(radius_px) + 1
    return cv2.blur(np.asarray(likeness, np.float32), (size, size),
                    borderType=cv2.BORDER_REFLECT)


def context_match(squared: np.ndarray, context: np.ndarray, weight: float,
                  region: np.ndarray | None = None) -> tuple[int, int] | None:
    """``(u, v)``: the pixel of smallest ``squared + weight * context`` (the first on ties).

    Args:
        squared: ``(H, W)`` squared descriptor distances to the query.
        context: ``(H, W)`` :func:`context_image` of the target.
        weight: The context's weight (0: the plain best match).
        region: Optional ``bool (H, W)``: search only there.

    Returns:
        The pixel, or None for an empty region.
    """
    score = np.asarray(squared, np.float32)
    if weight:
        score = score + np.float32(weight) * np.asarray(context, np.float32)
    if region is not None:
        region = np.asarray(region, dtype=bool)
        if not region.any():
            return None
        score = np.where(region, score, np.inf)
    flat = int(np.argmin(score))
    return flat % score.shape[1], flat // score.shape[1]
