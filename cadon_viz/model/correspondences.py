"""Self-supervised pixel correspondences from depth, camera poses and intrinsics.

Everything is batched over image pairs in torch and runs on whatever device the
inputs live on (no per-pixel Python loops):

* matches: pixels drawn uniformly on A's object mask, lifted with A's depth,
  reprojected into B, kept when B sees the same surface there (occlusion test
  against B's depth) and the pixel lies on B's mask;
* object non-matches: a match's pixel in A against a random pixel on B's
  object, at least ``min_nonmatch_px`` away from the true match;
* background non-matches: a match's pixel in A against a random pixel of B's
  background;
* pasted non-matches (synthetic clutter only): a match's pixel in A against a pixel of
  an object pasted over B, with a weight per pair (see ``cadon_viz/train/clutter.py``).

Pairs of images need enough camera motion to teach anything:
:func:`valid_pair_matrix` says which frame pairs qualify.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from cadon_viz.geometry import in_image, reproject, valid_depth


@dataclass(frozen=True)
class SamplingConfig:
    """How many correspondences to draw per image pair, and the tests they pass.

    Attributes:
        num_matches: Matches kept per pair (at most).
        match_attempts: Candidate pixels drawn on A's mask per pair.
        num_nonmatch_object: Object non-matches per pair.
        num_nonmatch_background: Background non-matches per pair.
        min_nonmatch_px: An object non-match lies at least this far from the true match.
        depth_abs_tol: Occlusion test tolerance in metres ...
        depth_rel_tol: ... plus this fraction of the depth.
        min_translation: Pairs need this much camera translation (metres) ...
        min_rotation_deg: ... or this much camera rotation (degrees).
    """

    num_matches: int = 1000
    match_attempts: int = 2000
    num_nonmatch_object: int = 3000
    num_nonmatch_background: int = 3000
    min_nonmatch_px: float = 5.0
    depth_abs_tol: float = 0.005
    depth_rel_tol: float = 0.01
    min_translation: float = 0.05
    min_rotation_deg: float = 10.0


@dataclass(frozen=True)
class PixelPairs:
    """Pixel pairs across a batch of image pairs.

    Attributes:
        uv_a: ``float (N, 2)`` pixel in image A of its pair.
        uv_b: ``float (N, 2)`` pixel in image B of its pair.
        pair: ``long (N,)`` index of the image pair in the batch.
    """

    uv_a: torch.Tensor
    uv_b: torch.Tensor
    pair: torch.Tensor

    def __len__(self) -> int:
        return int(self.pair.shape[0])

    def select(self, keep: torch.Tensor) -> PixelPairs:
        """The pairs where the boolean ``keep`` is true."""
        return PixelPairs(self.uv_a[keep], self.uv_b[keep], self.pair[keep])

    def to(self, device: torch.device | str) -> PixelPairs:
        return PixelPairs(self.uv_a.to(device), self.uv_b.to(device), self.pair.to(device))

    def count_per_pair(self, num_pairs: int) -> torch.Tensor:
        return torch.bincount(self.pair, minlength=num_pairs)


@dataclass(frozen=True)
class Correspondences:
    """Matches and non-matches for a batch of ``num_pairs`` image pairs (A, B).

    Attributes:
        matches: Pixels showing the same surface point in A and B.
        nonmatch_object: A pixel on the object in A against another point of B's object.
        nonmatch_background: A pixel on the object in A against B's background.
        num_pairs: Number of image pairs in the batch.
        nonmatch_pasted: A pixel on the object in A against an object pasted over B
            (synthetic clutter), or None.
        pasted_weight: ``(len(nonmatch_pasted),)`` weight of each pasted non-match, or None.
    """

    matches: PixelPairs
    nonmatch_object: PixelPairs
    nonmatch_background: PixelPairs
    num_pairs: int
    nonmatch_pasted: PixelPairs | None = None
    pasted_weight: torch.Tensor | None = None

    def to(self, device: torch.device | str) -> Correspondences:
        pasted = None if self.nonmatch_pasted is None else self.nonmatch_pasted.to(device)
        weight = None if self.pasted_weight is None else self.pasted_weight.to(device)
        return Correspondences(
            self.matches.to(device),
            self.nonmatch_object.to(device),
            self.nonmatch_background.to(device),
            self.num_pairs,
            pasted,
            weight,
        )


# --------------------------------------------------------------------------- pair selection


def camera_motion(T_a: np.ndarray, T_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translation (metres) and rotation angle (degrees) between camera poses.

    Args:
        T_a: ``(..., 4, 4)`` camera-to-world poses.
        T_b: ``(..., 4, 4)`` camera-to-world poses (broadcast against ``T_a``).
    """
    T_a, T_b = np.asarray(T_a, np.float64), np.asarray(T_b, np.float64)
    translation = np.linalg.norm(T_a[..., :3, 3] - T_b[..., :3, 3], axis=-1)
    R = np.swapaxes(T_a[..., :3, :3], -1, -2) @ T_b[..., :3, :3]
    cos = (np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0
    return translation, np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def valid_pair_matrix(
    poses: np.ndarray, min_translation: float, min_rotation_deg: float
) -> np.ndarray:
    """``bool (N, N)``: frame pairs with enough camera motion (never a frame with itself).

    Args:
        poses: ``(N, 4, 4)`` camera-to-world poses of one scene.
        min_translation: Metres of translation that suffice.
        min_rotation_deg: Degrees of rotation that suffice.
    """
    poses = np.asarray(poses, np.float64)
    translation, angle = camera_motion(poses[:, None], poses[None, :])
    ok = (translation >= min_translation) | (angle >= min_rotation_deg)
    np.fill_diagonal(ok, False)
    return ok


# --------------------------------------------------------------------------- sampling


def lookup(images: torch.Tensor, uv: torch.Tensor) -> torch.Tensor:
    """Nearest-pixel values of ``(P, H, W)`` images at ``(P, N, 2)`` positions (clamped)."""
    _, height, width = images.shape
    col = torch.round(uv[..., 0]).long().clamp(0, width - 1)
    row = torch.round(uv[..., 1]).long().clamp(0, height - 1)
    return images.flatten(1).gather(1, row * width + col)


def _draw(weights: torch.Tensor, n: int, generator: torch.Generator | None):
    """``n`` indices per row drawn with replacement in proportion to ``weights``.

    Returns the indices ``(P, n)`` and which rows had any weight ``(P,)``.
    """
    has_any = weights.sum(1) > 0
    safe = torch.where(has_any[:, None], weights, torch.ones_like(weights))
    return torch.multinomial(safe, n, replacement=True, generator=generator), has_any


def _pixels(flat_index: torch.Tensor, width: int) -> torch.Tensor:
    return torch.stack([flat_index % width, flat_index // width], dim=-1).float()


def _flatten(uv_a, uv_b, keep) -> PixelPairs:
    pair = torch.arange(keep.shape[0], device=keep.device)[:, None].expand_as(keep)
    return PixelPairs(uv_a[keep], uv_b[keep], pair[keep])


def find_matches(
    depth_a, mask_a, K_a, T_a, depth_b, mask_b, K_b, T_b,
    config: SamplingConfig = SamplingConfig(),
    generator: torch.Generator | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Candidate matches per pair, as dense ``(P, attempts)`` arrays.

    Args:
        depth_a: ``(P, H, W)`` depth of A in metres (0 = none); same for ``depth_b``.
        mask_a: ``(P, H, W)`` bool object mask of A; same for ``mask_b``.
        K_a: ``(P, 3, 3)`` intrinsics; same for ``K_b``.
        T_a: ``(P, 4, 4)`` camera-to-world pose; same for ``T_b``.
        config: Counts and tolerances.
        generator: Random generator on the inputs' device.

    Returns:
        ``uv_a`` ``(P, n, 2)``, ``uv_b`` ``(P, n, 2)`` and ``keep`` ``(P, n)``:
        the first ``num_matches`` candidates of each pair that passed every test.
    """
    _, height, width = depth_a.shape
    idx, _ = _draw(mask_a.flatten(1).float(), config.match_attempts, generator)
    uv_a = _pixels(idx, width)
    z_a = depth_a.flatten(1).gather(1, idx).float()
    ok = valid_depth(z_a) & mask_a.flatten(1).gather(1, idx)
    uv_b, z_b = reproject(
        uv_a, torch.where(ok, z_a, torch.ones_like(z_a)), K_a.float(), T_a.float(),
        K_b.float(), T_b.float(),
    )
    observed = lookup(depth_b.float(), uv_b)
    close = (observed - z_b).abs() <= config.depth_abs_tol + config.depth_rel_tol * z_b
    ok = ok & in_image(uv_b, height, width) & (z_b > 0) & valid_depth(observed) & close
    ok = ok & lookup(mask_b, uv_b)
    keep = ok & (torch.cumsum(ok.long(), dim=1) <= config.num_matches)
    uv_b = torch.where(keep[..., None], uv_b, torch.zeros_like(uv_b))
    return uv_a, uv_b, keep


def _nonmatches(
    uv_a, uv_b_true, keep, region_b, n, min_px, generator
) -> PixelPairs:
    """Pairs a kept match's A pixel with a random pixel of ``region_b`` ``(P, H, W)``."""
    if n <= 0:
        empty = uv_a.new_zeros((0, 2))
        return PixelPairs(empty, empty, torch.zeros(0, dtype=torch.long, device=uv_a.device))
    width = region_b.shape[-1]
    which, has_match = _draw(keep.float(), n, generator)
    src_a = uv_a.gather(1, which[..., None].expand(-1, -1, 2))
    true_b = uv_b_true.gather(1, which[..., None].expand(-1, -1, 2))
    idx_b, has_region = _draw(region_b.flatten(1).float(), n, generator)
    uv_b = _pixels(idx_b, width)
    far = ((uv_b - true_b) ** 2).sum(-1) >= min_px**2
    ok = far & (has_match & has_region)[:, None]
    return _flatten(src_a, uv_b, ok)


def sample_correspondences(
    depth_a, mask_a, K_a, T_a, depth_b, mask_b, K_b, T_b,
    config: SamplingConfig = SamplingConfig(),
    generator: torch.Generator | None = None,
    background_b: torch.Tensor | None = None,
    pasted_b: torch.Tensor | None = None,
    num_nonmatch_pasted: int = 0,
) -> Correspondences:
    """Matches, object non-matches and background non-matches for a batch of pairs.

    Arguments are as for :func:`find_matches`; all tensors on one device.

    Args:
        background_b: ``bool (P, H, W)`` where B's background non-matches are drawn
            (None: everywhere off ``mask_b``).
        pasted_b: ``bool (P, H, W)`` pixels of objects pasted over B; with it,
            ``num_nonmatch_pasted`` non-matches per pair land there (``nonmatch_pasted``).
    """
    if depth_a.ndim != 3 or depth_a.shape != depth_b.shape:
        raise ValueError(
            f"depth_a and depth_b must both be (P, H, W), got {tuple(depth_a.shape)} and "
            f"{tuple(depth_b.shape)}"
        )
    mask_a, mask_b = mask_a.bool(), mask_b.bool()
    uv_a, uv_b, keep = find_matches(
        depth_a, mask_a, K_a, T_a, depth_b, mask_b, K_b, T_b, config, generator
    )
    obj = _nonmatches(
        uv_a, uv_b, keep, mask_b, config.num_nonmatch_object, config.min_nonmatch_px, generator
    )
    background = ~mask_b if background_b is None else background_b.bool()
    bg = _nonmatches(uv_a, uv_b, keep, background, config.num_nonmatch_background, 0.0,
                     generator)
    pasted = None
    if pasted_b is not None:
        pasted = _nonmatches(uv_a, uv_b, keep, pasted_b.bool(), num_nonmatch_pasted, 0.0,
                             generator)
    return Correspondences(_flatten(uv_a, uv_b, keep), obj, bg, int(depth_a.shape[0]), pasted)

