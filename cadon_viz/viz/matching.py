"""One click's work, without viser: cached descriptors in, match pictures out.

The maths (best match, distances, 3D point) is the model stage's
:mod:`cadon_viz.model.query`; this module only colours and packages it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import torch

from cadon_viz.model.context import context_match
from cadon_viz.model.query import (
    best_match,
    distance_image,
    pixel_to_world,
    squared_distance_image,
)
from cadon_viz.viz.cache import FrameRecord, RegionIndex
from cadon_viz.viz.colours import heat_colours
from cadon_viz.viz.drawing import blend, draw_marker


@dataclass(frozen=True, eq=False)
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
        heat: ``uint8 (h, w, 3)`` colours of ``exp(-d / kernel)`` at the heatmap's
            resolution (the app's browser stretches and blends it over the target).
        base: The target's ``uint8 (H, W, 3)`` image (not a copy).
        alpha: Opacity of the heatmap over the target.
        marker_colour: RGB colour of the crosshair at the match.
    """

    model: str
    target: str
    source_uv: tuple[int, int]
    uv: tuple[int, int]
    distance: float
    point_world: np.ndarray | None
    heat: np.ndarray
    base: np.ndarray
    alpha: float = 0.6
    marker_colour: tuple[int, int, int] = (0, 255, 0)

    @cached_property
    def image(self) -> np.ndarray:
        """``uint8 (H, W, 3)``: the heatmap blended over the target, with a crosshair at
        the match (made on first use: Rerun, tests)."""
        import cv2

        height, width = self.base.shape[:2]
        colours = self.heat
        if colours.shape[:2] != (height, width):
            colours = cv2.resize(colours, (width, height), interpolation=cv2.INTER_LINEAR)
        return draw_marker(blend(self.base, colours, self.alpha), self.uv[0], self.uv[1],
                           self.marker_colour)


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
    context: tuple[np.ndarray, float] | None = None,
) -> MatchResult:
    """Best match, heatmap colours and grasp point of one (target, model) pair.

    Args:
        model: Model name, carried into the result.
        query: ``(D,)`` descriptor of the clicked source pixel.
        target: The target frame (in memory).
        target_desc: ``(D, H, W)`` cached descriptors of the target.
        source_uv: The clicked pixel, carried into the result.
        kernel: Heatmap kernel ``exp(-d / kernel)``.
        alpha: Opacity of the heatmap over the image.
        heat_desc: Optional coarser copy of ``target_desc`` (e.g. every second pixel)
            to colour the heatmap from.
        marker_colour: RGB colour of the crosshair at the match.
        index: Optional :func:`cadon_viz.viz.cache.pixel_index` of ``target_desc`` for
            the best match (exact; among equally near pixels it may pick another one
            than a scan would), or a :class:`cadon_viz.viz.cache.RegionIndex` to search
            some pixels only (an empty region falls back to the whole image).
        context: Optional ``(context image, weight)`` of the object context search
            (:mod:`cadon_viz.model.context`); it takes the place of ``index``'s search, within
            the index's region when that is a :class:`RegionIndex`.
    """
    if isinstance(index, RegionIndex):
        index = None if index.tree is None else index
    if context is not None:
        squared = squared_distance_image(query, target_desc).numpy()
        region = None
        if isinstance(index, RegionIndex):  # the search above the table, with the context
            region = np.zeros(squared.shape, bool)
            region.flat[index.flat] = True
        uv = context_match(squared, *context, region=region)
        dist = float(np.sqrt(squared[uv[1], uv[0]]))
    elif index is None:
        uv, dist = best_match(query, target_desc)
    elif isinstance(index, RegionIndex):
        uv, dist = nearest_in_region(index, query)
    else:
        uv, dist = nearest_pixel(index, query, target_desc.shape[2])
    coarse = target_desc if heat_desc is None else heat_desc
    heat = heat_colours(distance_image(query, coarse).numpy(), kernel)
    point = None
    if uv[0] >= 0:
        point = pixel_to_world(uv, target.depth, target.K, target.T_world_camera)
    return MatchResult(model, target.label, source_uv, (int(uv[0]), int(uv[1])), float(dist),
                       point, heat, target.rgb, float(alpha), tuple(marker_colour))


def nearest_in_region(index: RegionIndex, query: torch.Tensor) -> tuple[tuple[int, int], float]:
    """``((u, v), distance)`` of the region's pixel nearest ``query``."""
    q = query.detach().to("cpu", torch.float64).numpy()
    dist, j = index.tree.query(q, k=1)
    flat = int(index.flat[int(j)])
    return (flat % index.width, flat // index.width), float(dist)


def nearest_pixel(index, query: torch.Tensor, width: int) -> tuple[tuple[int, int], float]:
    """``((u, v), distance)`` of the pixel nearest ``query`` in a pixel index."""
    q = query.detach().to("cpu", torch.float64).numpy()
    dist, flat = index.query(q, k=1)
    return (int(flat) % width, int(flat) // width), float(dist)
