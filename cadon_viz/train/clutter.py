"""Synthetic clutter pairs: a training pair with objects of other sequences pasted over it.

With probability ``clutter.synthetic`` a pair (A, B) of one sequence becomes a synthetic
multi-object pair (Dense Object Nets' SYNTHETIC_MULTI_OBJECT type): 1 to
``clutter.objects`` objects, each cut by its capture mask from a random frame of another
training sequence, are pasted near the anchor object in B (and in A with ``into="both"``).
Then

* A's anchors are drawn on A's object where nothing was pasted over it;
* a match is kept only if its pixel in B is not under a pasted object (occlusion);
* B's object and background non-matches avoid pasted pixels;
* ``clutter.pasted_nonmatches`` pairs per image pair put A's object against pasted pixels
  of B, each weighted by ``weight(anchor sequence, donor sequence)``: the variant's rule
  (1 for DON, by class for DON+Hard, the graph's confidence c for DON+Soft, by category
  for the +GT variants).

Augmentation then warps the composite: the random background replaces pixels off both the
anchor object and the pasted ones, so pasted objects stay in the picture.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import torch

from cadon_viz.model.augment import augment_images, warp_correspondences, warp_images
from cadon_viz.model.correspondences import Correspondences, sample_correspondences
from cadon_viz.model.paste import owner_at, paste_objects, placement
from cadon_viz.train.config import TrainConfig
from cadon_viz.train.frames import FrameStore, FrameTensors

PastedWeight = Callable[[int, int], float]


@dataclass(frozen=True)
class Donors:
    """Objects to paste over one side of a batch of pairs.

    Attributes:
        scene: ``(p, k)`` donor sequence per slot, -1 for an empty slot.
        position: ``(p, k)`` frame position in that sequence.
    """

    scene: np.ndarray
    position: np.ndarray


def draw_donors(chosen: np.ndarray, anchors: list[int], frames_per_scene: np.ndarray,
                most: int, rng: np.random.Generator) -> Donors:
    """1 to ``most`` donors (uniform over the other sequences and their frames) for each
    chosen pair; none for the others, or when there is no other sequence."""
    p, n_scenes = len(chosen), len(frames_per_scene)
    scene = np.full((p, most), -1, dtype=np.int64)
    position = np.zeros((p, most), dtype=np.int64)
    for i in range(p):
        if not chosen[i] or n_scenes < 2:
            continue
        for j in range(int(rng.integers(1, most + 1))):
            other = int(rng.integers(n_scenes - 1))
            other += other >= anchors[i]
            scene[i, j] = other
            position[i, j] = int(rng.integers(frames_per_scene[other]))
    return Donors(scene, position)


def paste_donors(store: FrameStore, frames: FrameTensors, images: torch.Tensor,
                 donors: Donors, rng: np.random.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Pastes ``donors`` over ``images`` (the frames' colour in [0, 1]).

    Returns:
        The composite images and the ``long (p, H, W)`` owner slot (-1: no pasted object).
    """
    p, k = donors.scene.shape
    _, _, height, width = images.shape
    donor_images = images.new_zeros((p, k, 3, height, width))
    donor_masks = torch.zeros((p, k, height, width), dtype=torch.bool, device=images.device)
    M = np.zeros((p, k, 2, 3), dtype=np.float32)
    M[..., 0, 0] = M[..., 1, 1] = 1.0
    anchor_masks = frames.mask.cpu().numpy()
    for i, j in zip(*np.nonzero(donors.scene >= 0), strict=True):
        donor = store.get(int(donors.scene[i, j]), int(donors.position[i, j]))
        donor_images[i, j] = donor.rgb[0].to(images.device).float() / 255.0
        donor_masks[i, j] = donor.mask[0].to(images.device)
        M[i, j] = placement(anchor_masks[i], donor.mask[0].numpy(), rng)
    return paste_objects(images, donor_images, donor_masks, torch.from_numpy(M))


def pasted_weights(donors: Donors, anchors: list[int], weight: PastedWeight) -> np.ndarray:
    """``(p, k)`` weight of each slot's pasted pixels as non-matches of the anchor object."""
    out = np.zeros(donors.scene.shape, dtype=np.float32)
    for i, j in zip(*np.nonzero(donors.scene >= 0), strict=True):
        out[i, j] = weight(anchors[i], int(donors.scene[i, j]))
    return out


@dataclass(frozen=True)
class ClutterPairs:
    """A batch of (possibly) cluttered pairs, augmented.

    Attributes:
        images_a: ``float (p, 3, H, W)`` in [0, 1]; ``images_b`` likewise.
        masks_a: ``bool (p, H, W)`` the anchor object where it is visible; ``masks_b`` too.
        corr: Correspondences, with the weighted pasted non-matches.
        synthetic: ``bool (p,)`` which pairs are synthetic clutter pairs.
        owner_b: ``long (p, H, W)`` pasted slot over B before augmentation (-1: none).
        donors_b: What was pasted over B, by slot.
        anchors: The training sequence of each pair.
    """

    images_a: torch.Tensor
    masks_a: torch.Tensor
    images_b: torch.Tensor
    masks_b: torch.Tensor
    corr: Correspondences
    synthetic: np.ndarray
    owner_b: torch.Tensor
    donors_b: Donors
    anchors: tuple[int, ...]


def clutter_pairs(store: FrameStore, frames_per_scene: np.ndarray, config: TrainConfig,
                  a: FrameTensors, b: FrameTensors, anchors: list[int], weight: PastedWeight,
                  host: np.random.Generator, generator: torch.Generator) -> ClutterPairs:
    """Frames A, B of the anchor sequences ``anchors`` as (possibly) cluttered pairs.

    Args:
        store: Frames of the training sequences (the donors come from it).
        frames_per_scene: Frames in each training sequence.
        config: The run's configuration (``clutter``, ``sampling``, ``augmentation``).
        a: Frames A (batch ``p``); ``b`` frames B.
        anchors: Training sequence of each pair.
        weight: ``weight(anchor, donor)`` of pasted pixels as non-matches.
        host: Host random generator of the step.
        generator: Device random generator of the step.
    """
    cfg = config.clutter
    p = len(anchors)
    chosen = host.random(p) < cfg.synthetic
    images_a, images_b = a.rgb.float() / 255.0, b.rgb.float() / 255.0
    owner_a = torch.full_like(a.mask, -1, dtype=torch.long)
    if cfg.into == "both":
        images_a, owner_a = paste_donors(
            store, a, images_a, draw_donors(chosen, anchors, frames_per_scene, cfg.objects, host),
            host)
    donors_b = draw_donors(chosen, anchors, frames_per_scene, cfg.objects, host)
    images_b, owner_b = paste_donors(store, b, images_b, donors_b, host)
    visible_a, visible_b = a.mask & (owner_a < 0), b.mask & (owner_b < 0)
    corr = sample_correspondences(
        a.depth, visible_a, a.K, a.T_world_camera, b.depth, visible_b, b.K, b.T_world_camera,
        config.sampling, generator, background_b=~b.mask & (owner_b < 0),
        pasted_b=owner_b >= 0, num_nonmatch_pasted=cfg.pasted_nonmatches,
    )
    table = torch.as_tensor(pasted_weights(donors_b, anchors, weight), device=images_b.device)
    pasted = corr.nonmatch_pasted
    slot = owner_at(owner_b, pasted.pair, pasted.uv_b)
    corr = replace(corr, pasted_weight=table[pasted.pair, slot.clamp_min(0)])
    if config.augment:
        height, width = images_a.shape[-2:]
        shown = torch.cat([visible_a | (owner_a >= 0), visible_b | (owner_b >= 0)])
        out, _, M = augment_images(torch.cat([images_a, images_b]), shown,
                                   config.augmentation, generator)
        visible = warp_images(torch.cat([visible_a, visible_b])[:, None].float(), M,
                              mode="nearest")[:, 0] > 0.5
        corr = warp_correspondences(corr, M[:p], M[p:], height, width)
        images_a, images_b = out[:p], out[p:]
        visible_a, visible_b = visible[:p], visible[p:]
    return ClutterPairs(images_a, visible_a, images_b, visible_b, corr, chosen, owner_b,
                        donors_b, tuple(anchors))
