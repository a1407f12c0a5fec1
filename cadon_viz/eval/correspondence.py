"""Correspondence evaluation on a keypoint benchmark: errors, CDF plots, metrics.

For every evaluation pair (see :mod:`cadon_viz.eval.pairs`) each method
describes the query and the target image, takes the query keypoint's
descriptor and finds its best match by L2 over the *whole* target image (in clutter
frames, for a method that carries an object context, by :mod:`cadon_viz.model.context`). The
error is the pixel distance to the nearest acceptable answer over the image
diagonal; where depth is present, the 3D distance between the matched and the
true surface points is recorded too. DON's measures of each pair (the fraction of false
positives over the image and over the target's object pixels, and the descriptor distance
to the true match; :mod:`cadon_viz.eval.measures`) come from the same descriptors.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np
import torch
from tqdm import tqdm

from cadon_viz.data.foreground import frame_above_table
from cadon_viz.data.keypoints import KeypointFile
from cadon_viz.data.scene import Dataset, Frame
from cadon_viz.eval.measures import pair_measures
from cadon_viz.eval.metrics import summarise
from cadon_viz.eval.pairs import EvalPair, evaluation_pairs, pair_error
from cadon_viz.model.context import (
    ObjectContext,
    clicked_object,
    context_match,
    target_context,
)
from cadon_viz.model.query import best_match, pixel_to_world, squared_distance_image
from cadon_viz.model.scale import describe_as


class Describer(Protocol):
    """Anything that maps ``uint8 (B, H, W, 3)`` images to ``(B, D, H, W)`` descriptors (and
    may describe clutter frames its own way: :func:`cadon_viz.model.scale.describe_as`)."""

    def describe(self, images: np.ndarray) -> torch.Tensor: ...


@dataclass(frozen=True)
class MethodResult:
    """Errors of one method on one target kind.

    Attributes:
        errors: ``(P,)`` pixel error over the image diagonal, one per pair.
        errors_3d: ``(P,)`` metres between matched and true surface points (NaN without depth).
        false_positives: ``(P,)`` share of the target's pixels at least as close to the query
            as the true match (:func:`cadon_viz.eval.measures.false_positive_fraction`).
        false_positives_masked: ``(P,)`` the same share over the target's object pixels
            (NaN without a mask).
        true_distances: ``(P,)`` descriptor distance from the query to the true match.
    """

    errors: np.ndarray
    errors_3d: np.ndarray
    false_positives: np.ndarray = field(default_factory=lambda: np.zeros(0))
    false_positives_masked: np.ndarray = field(default_factory=lambda: np.zeros(0))
    true_distances: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def metrics(self) -> dict[str, float]:
        out = summarise(self.errors)
        finite = self.errors_3d[np.isfinite(self.errors_3d)]
        out["median_3d_m"] = float(np.median(finite)) if finite.size else float("nan")
        out["pairs_3d"] = int(finite.size)
        return out


class _DescriptorCache:
    """Descriptors of each (method, image) computed once; images read once."""

    def __init__(self, frame_of: Callable[[int], Frame], describer: Describer,
                 is_clutter: Callable[[int], bool] = lambda image_id: False):
        self.frame_of = frame_of
        self.describer = describer
        self.is_clutter = is_clutter
        self.cache: dict[int, torch.Tensor] = {}

    def __call__(self, image_id: int) -> torch.Tensor:
        if image_id not in self.cache:
            rgb = np.array(self.frame_of(image_id).rgb())  # writable copy for torch
            described = describe_as(self.describer, rgb[None], self.is_clutter(image_id))
            self.cache[image_id] = described[0].float().cpu()
        return self.cache[image_id]


def _surface_point(frame: Frame, uv: np.ndarray) -> np.ndarray:
    p = pixel_to_world((float(uv[0]), float(uv[1])), np.asarray(frame.depth()), frame.K,
                       frame.T_world_camera)
    return np.full(3, np.nan) if p is None else p


def object_mask(frame: Frame) -> np.ndarray | None:
    """``bool (H, W)`` pixels of any object in ``frame`` (its instance mask, else its object
    mask), or None when the frame has neither."""
    if frame.instance_mask_path.is_file():
        return frame.instance_mask() > 0
    if frame.mask_path.is_file():
        return np.asarray(frame.mask(), dtype=bool)
    return None


def _frame_lookup(dataset: Dataset, content: KeypointFile) -> Callable[[int], Frame]:
    images = {i.id: i for i in content.images}

    def frame_of(image_id: int) -> Frame:
        record = images[image_id]
        return dataset.scene(record.scene).frame(record.frame)

    return frame_of


class _ContextCache:
    """The object context of a (query image, target image): the query frame's object
    descriptors (above the table of its depth) kept per query image, the context image of
    the last target."""

    def __init__(self, context: ObjectContext, frame_of: Callable[[int], Frame],
                 describe: Callable[[int], torch.Tensor]):
        self.context, self.frame_of, self.describe = context, frame_of, describe
        self.objects: dict[int, torch.Tensor] = {}
        self.last: tuple[tuple[int, int], np.ndarray] | None = None

    def match(self, query_image: int, uv: tuple[int, int], target_image: int) -> tuple[int, int]:
        """The object context match of the query image's pixel ``uv`` in the target."""
        source, target = self.describe(query_image), self.describe(target_image)
        if query_image not in self.objects:
            frame = self.frame_of(query_image)
            self.objects[query_image] = clicked_object(
                source, frame_above_table(frame), self.context)
        if self.last is None or self.last[0] != (query_image, target_image):
            image = target_context(target, self.objects[query_image], self.context)
            self.last = ((query_image, target_image), image)
        squared = squared_distance_image(source[:, uv[1], uv[0]], target).numpy()
        return context_match(squared, self.last[1], self.context.weight)


def evaluate(
    dataset: Dataset,
    content: KeypointFile,
    methods: dict[str, Describer],
    target_kind: str,
    max_pairs: int | None = 2000,
    seed: int = 0,
    progress: bool = True,
) -> dict[str, MethodResult]:
    """Errors of every method on the pairs of one target kind."""
    pairs = evaluation_pairs(content, target_kind, max_pairs=max_pairs, seed=seed)
    frame_of = _frame_lookup(dataset, content)
    kinds = {i.id: i.kind for i in content.images}
    results = {}
    for name, describer in methods.items():
        cache = _DescriptorCache(frame_of, describer,
                                 lambda image_id: kinds[image_id] == "multi_object")
        context = getattr(describer, "context", None)
        contexts = None if context is None else _ContextCache(context, frame_of, cache)
        errors, errors_3d, measures = [], [], []
        masks: dict[int, np.ndarray | None] = {}
        it: Iterable[EvalPair] = pairs
        if progress:
            it = tqdm(pairs, desc=f"{name} ({target_kind})", unit="pair")
        for pair in it:
            query_desc = cache(pair.query_image)
            u, v = (int(round(c)) for c in pair.query_uv)
            if contexts is not None and kinds[pair.target_image] == "multi_object":
                # the object context search, a setting for clutter frames as the scale is
                mu, mv = contexts.match(pair.query_image, (u, v), pair.target_image)
            else:
                (mu, mv), _ = best_match(query_desc[:, v, u], cache(pair.target_image))
            target = frame_of(pair.target_image)
            if pair.target_image not in masks:
                masks[pair.target_image] = object_mask(target)
            measures.append(pair_measures(query_desc[:, v, u], cache(pair.target_image),
                                          pair.target_uv, masks[pair.target_image]))
            errors.append(pair_error(pair, np.array([mu, mv]), target.width, target.height))
            matched = _surface_point(target, np.array([mu, mv]))
            truths = np.stack([_surface_point(target, t) for t in pair.target_uv])
            errors_3d.append(np.nanmin(np.linalg.norm(truths - matched, axis=1))
                             if np.isfinite(truths).any() and np.isfinite(matched).all()
                             else np.nan)
        results[name] = MethodResult(
            np.asarray(errors), np.asarray(errors_3d),
            np.array([m.false_positives for m in measures], dtype=np.float64),
            np.array([m.false_positives_masked for m in measures], dtype=np.float64),
            np.array([m.true_distance for m in measures], dtype=np.float64))
        cache.cache.clear()
    return results


def plot_cdfs(results: dict[str, dict[str, MethodResult]], out: Path,
              max_error: float = 0.25) -> Path:
    """One figure, a panel per target kind, every method's CDF on each (as in the paper)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cadon_viz.eval.metrics import cdf

    kinds = list(results)
    fig, axes = plt.subplots(1, len(kinds), figsize=(5.2 * len(kinds), 4.2), squeeze=False)
    grid = np.linspace(0, max_error, 400)
    titles = {"single_object": "single-object targets", "multi_object": "multi-object targets"}
    for ax, kind in zip(axes[0], kinds, strict=True):
        for name, result in results[kind].items():
            ax.plot(grid, cdf(result.errors, grid), label=f"{name} (n={result.errors.size})")
        ax.set_title(titles.get(kind, kind))
        ax.set_xlabel("pixel error / image diagonal")
        ax.set_ylabel("fraction of pairs")
        ax.set_xlim(0, max_error)
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
