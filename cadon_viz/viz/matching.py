"""One click's work, without viser: cached descriptors in, match pictures out.

The maths (best match, distances, 3D point) is the model stage's
:mod:`cadon_viz.model.infer`; this module only colours and packages it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from cadon_viz.model import infer
from cadon_viz.viz.cache import FrameRecord
from cadon_viz.viz.pure import blend, draw_marker, heat_colours


@dataclass(frozen=True)
class MatchResult:
    """The best match of a source pixel in one target image, for one model.

    Attributes:
        model: Model name.
        target: Target frame label.
        source_uv: The clicked source pixel ``(u, v)``.
        uv: Best-matching target pixel ``(u, v)``.
        distance: Descriptor distance of the match.
        point_world: The match's 3D point from the target's depth and pose
            (the grasp point), None where the target has no depth there.
        image: ``uint8 (H, W, 3)`` heatmap over the target with a marker at the match.
    """

    model: str
    target: str
    source_uv: tuple[int, int]
    uv: tuple[int, int]
    distance: float
    point_world: np.ndarray | None
    image: np.ndarray


def match_one(
    model: str,
    query: torch.Tensor,
    target: FrameRecord,
    target_desc: torch.Tensor,
    source_uv: tuple[int, int],
    kernel: float,
    alpha: float = 0.6,
    heat_desc: torch.Tensor | None = None,
    marker_colour: tuple[int, int, int] = (0, 255, 0),
    index=None,
) -> MatchResult:
    """Best match, heatmap picture and grasp point of one (target, model) pair.

    Args:
        model: Model name, carried into the result.
        query: ``(D,)`` descriptor of the clicked source pixel.
        target: The target frame (in memory).
        target_desc: ``(D, H, W)`` cached descriptors of the target.
        source_uv: The clicked pixel, carried into the result.
        kernel: Heatmap kernel ``exp(-d / kernel)``.
        alpha: Opacity of the heatmap over the image.
        heat_desc: Optional coarser copy of ``target_desc`` (e.g. every second pixel)
            to draw the heatmap from; it is coloured, then resized to the image.
        marker_colour: RGB colour of the crosshair at the match.
        index: Optional :func:`cadon_viz.viz.cache.pixel_index` of ``target_desc`` for
            the best match (exact; among equally near pixels it may pick another one
            than a scan would).
    """
    import cv2

    if index is None:
        uv, dist = infer.best_match(query, target_desc)
    else:
        uv, dist = nearest_pixel(index, query, target_desc.shape[2])
    coarse = target_desc if heat_desc is None else heat_desc
    distance = infer.distance_image(query, coarse).numpy()
    height, width = target.rgb.shape[:2]
    colours = heat_colours(distance, kernel)
    if colours.shape[:2] != (height, width):
        colours = cv2.resize(colours, (width, height), interpolation=cv2.INTER_LINEAR)
    picture = draw_marker(blend(target.rgb, colours, alpha), uv[0], uv[1], marker_colour)
    point = None
    if uv[0] >= 0:
        point = infer.pixel_to_world(uv, target.depth, target.K, target.T_world_camera)
    return MatchResult(model, target.label, source_uv, (int(uv[0]), int(uv[1])), float(dist),
                       point, picture)


def nearest_pixel(index, query: torch.Tensor, width: int) -> tuple[tuple[int, int], float]:
    """``((u, v), distance)`` of the pixel nearest ``query`` in a pixel index."""
    q = query.detach().to("cpu", torch.float64).numpy()
    dist, flat = index.query(q, k=1)
    return (int(flat) % width, int(flat) // width), float(dist)
