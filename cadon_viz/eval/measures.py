"""Dense Object Nets' per-pair evaluation measures, as small pure tensor functions.

For one evaluation pair (a query descriptor and a target descriptor image with its
acceptable answers, see :mod:`cadon_viz.eval.pairs`):

* :func:`true_match_distance`: the descriptor distance from the query to the true match, the
  acceptable answer whose descriptor is nearest the query;
* :func:`false_positive_fraction`: the share of the target's pixels (or of the pixels of a
  region, e.g. the target's object mask: DON's "masked" variant) whose descriptor is at least
  as close to the query as the true match's, the answer pixels themselves not counted;
* :func:`pair_measures`: both (and the masked variant) from one distance image.

The 3D error of the best match is :attr:`MethodResult.errors_3d` (metres) and is reported in
centimetres by :mod:`cadon_viz.eval.measure_stats`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from cadon_viz.model.query import squared_distance_image


def answer_pixels(target_uv: np.ndarray, height: int, width: int) -> torch.Tensor:
    """``int64 (M, 2)`` pixel ``(u, v)`` of each acceptable answer, rounded and clipped.

    Args:
        target_uv: ``(M, 2)`` answer positions (pixel centres at integers).
        height: Image height.
        width: Image width.
    """
    uv = torch.as_tensor(np.asarray(target_uv, dtype=np.float64).reshape(-1, 2)).round().long()
    uv[:, 0] = uv[:, 0].clamp(0, width - 1)
    uv[:, 1] = uv[:, 1].clamp(0, height - 1)
    return uv


def true_match_distance(squared: torch.Tensor, answers: torch.Tensor) -> float:
    """Descriptor distance to the true match: the answer pixel nearest the query.

    Args:
        squared: ``(H, W)`` squared descriptor distances to the query.
        answers: ``int64 (M, 2)`` answer pixels ``(u, v)`` (:func:`answer_pixels`).
    """
    at = squared[answers[:, 1], answers[:, 0]]
    return float(at.min().clamp_min(0).sqrt())


def false_positive_fraction(squared: torch.Tensor, answers: torch.Tensor,
                            region: torch.Tensor | None = None) -> float:
    """Share of the region's pixels at least as close to the query as the true match.

    Ties count as false positives (a model that cannot tell them apart could match any of
    them); the answer pixels are acceptable matches and never count.

    Args:
        squared: ``(H, W)`` squared descriptor distances to the query.
        answers: ``int64 (M, 2)`` answer pixels ``(u, v)``.
        region: Optional ``bool (H, W)``: count only these pixels (and divide by their
            number); ``None`` is the whole image.

    Returns:
        A fraction in ``[0, 1]``; NaN for an empty region.
    """
    inside = (torch.ones_like(squared, dtype=torch.bool) if region is None
              else torch.as_tensor(region, dtype=torch.bool))
    total = int(inside.sum())
    if total == 0:
        return float("nan")
    threshold = squared[answers[:, 1], answers[:, 0]].min()
    closer = (squared <= threshold) & inside
    closer[answers[:, 1], answers[:, 0]] = False
    return float(closer.sum()) / total


@dataclass(frozen=True)
class PairMeasures:
    """DON's measures of one pair.

    Attributes:
        false_positives: Share of the target image's pixels at least as close as the true match.
        false_positives_masked: The same share over the target's object pixels (NaN
            without a mask).
        true_distance: Descriptor distance from the query to the true match.
    """

    false_positives: float
    false_positives_masked: float
    true_distance: float


def pair_measures(query: torch.Tensor, target: torch.Tensor, target_uv: np.ndarray,
                  object_mask: np.ndarray | torch.Tensor | None = None) -> PairMeasures:
    """DON's measures of one pair from its descriptors.

    Args:
        query: ``(D,)`` query descriptor.
        target: ``(D, H, W)`` target descriptor image.
        target_uv: ``(M, 2)`` acceptable answers in the target.
        object_mask: Optional ``bool (H, W)`` object pixels of the target.
    """
    squared = squared_distance_image(query, target.float()).cpu()
    answers = answer_pixels(target_uv, *squared.shape)
    region = (None if object_mask is None else object_mask
              if isinstance(object_mask, torch.Tensor)
              else torch.from_numpy(np.array(object_mask, dtype=bool)))
    masked = (float("nan") if region is None
              else false_positive_fraction(squared, answers, region))
    return PairMeasures(false_positive_fraction(squared, answers), masked,
                        true_match_distance(squared, answers))
