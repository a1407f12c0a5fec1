"""Synthetic clutter: masked objects pasted over an image, as small pure tensor functions.

An object cut from another frame (its capture mask) is placed over an image by an
affine map (scale about its centre, then a shift), so that it lands beside or over the
image's own object. The result is the composite image and an *owner* map: at each pixel
the slot of the pasted object on top, or -1 where the image shows itself. Pixels with an
owner are hidden from the image's own object: a match that lands there is occluded.
"""

from __future__ import annotations

import numpy as np
import torch

from cadon_viz.model.augment import warp_images


def mask_disc(mask: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Centroid ``(u, v)`` and equal-area radius of a ``bool (H, W)`` mask; None if empty."""
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        return None
    return np.array([cols.mean(), rows.mean()]), float(np.sqrt(rows.size / np.pi))


def placement(
    anchor_mask: np.ndarray, donor_mask: np.ndarray, rng: np.random.Generator,
    scale_range: tuple[float, float] = (0.8, 1.25), reach: tuple[float, float] = (0.4, 1.2),
) -> np.ndarray:
    """``(2, 3)`` map from donor pixels to image pixels that puts the donor's object near
    the anchor's: scaled about its centre, its centre moved to a random direction at
    ``reach`` times the sum of both objects' radii from the anchor's centre (so the two
    touch or overlap). Without an anchor object the centre is uniform over the image.

    Args:
        anchor_mask: ``bool (H, W)`` the image's own object.
        donor_mask: ``bool (H, W)`` the pasted object in its own frame.
        rng: Host random generator.
        scale_range: Range of the uniform scale factor.
        reach: Range of the centre distance, in units of the summed radii.
    """
    height, width = anchor_mask.shape
    donor = mask_disc(donor_mask)
    centre_d, radius_d = donor if donor is not None else (np.array([width, height]) / 2, 0.0)
    scale = rng.uniform(*scale_range)
    anchor = mask_disc(anchor_mask)
    if anchor is None:
        target = rng.uniform([0, 0], [width - 1, height - 1])
    else:
        angle = rng.uniform(0, 2 * np.pi)
        distance = rng.uniform(*reach) * (anchor[1] + scale * radius_d)
        target = anchor[0] + distance * np.array([np.cos(angle), np.sin(angle)])
    M = np.zeros((2, 3))
    M[0, 0] = M[1, 1] = scale
    M[:, 2] = target - scale * centre_d
    return M


def paste_objects(
    images: torch.Tensor, donor_images: torch.Tensor, donor_masks: torch.Tensor,
    M: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Pastes ``k`` masked donors over each image; later slots lie on top of earlier ones.

    Args:
        images: ``float (p, 3, H, W)``.
        donor_images: ``float (p, k, 3, H, W)`` frames the donors are cut from.
        donor_masks: ``bool (p, k, H, W)`` the donors' masks (all false: an empty slot).
        M: ``(p, k, 2, 3)`` donor-to-image pixel maps.

    Returns:
        The composite images and ``long (p, H, W)`` owner: the donor slot on top, or -1.
    """
    p, k, _, height, width = donor_images.shape
    owner = torch.full((p, height, width), -1, dtype=torch.long, device=images.device)
    if k == 0:
        return images, owner
    flat_M = M.reshape(p * k, 2, 3).to(images.device)
    warped = warp_images(donor_images.reshape(p * k, 3, height, width), flat_M)
    warped_masks = warp_images(donor_masks.reshape(p * k, 1, height, width).float(), flat_M,
                               mode="nearest")[:, 0] > 0.5
    warped = warped.reshape(p, k, 3, height, width).to(images.dtype)
    warped_masks = warped_masks.reshape(p, k, height, width)
    out = images
    for slot in range(k):
        on = warped_masks[:, slot]
        out = torch.where(on[:, None], warped[:, slot], out)
        owner = torch.where(on, torch.full_like(owner, slot), owner)
    return out, owner


def owner_at(owner: torch.Tensor, pair: torch.Tensor, uv: torch.Tensor) -> torch.Tensor:
    """Owner slot ``(N,)`` at nearest pixels ``uv (N, 2)`` of images ``pair (N,)``."""
    _, height, width = owner.shape
    col = torch.round(uv[:, 0]).long().clamp(0, width - 1)
    row = torch.round(uv[:, 1]).long().clamp(0, height - 1)
    return owner[pair, row, col]
