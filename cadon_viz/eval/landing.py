"""Where a click lands: what lies under the best match of a click in cluttered scenes.

A user clicks an object in one image and looks at where its best match lands in a
cluttered scene. :func:`landing` scores that for many clicks at once. Each click is a
seeded object pixel of a held-out single-object frame (and, optionally, of frames of
training sequences: :mod:`cadon_viz.eval.landing_split` reports held-out and training
instances apart). It is matched, over the whole image and, separately, over the clutter
frame's object pixels only (DON's "masked" search), into every clutter frame that shows an
object of the clicked category. The ground-truth instance mask under each match sorts it
into one of :data:`~cadon_viz.eval.landing_rates.OUTCOMES` (:mod:`cadon_viz.eval.landing_rates`
turns them into rates). The truth is used to report only, never to train.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from cadon_viz.data.foreground import frame_above_table
from cadon_viz.data.scene import Dataset, Frame, ObjectInfo, Scene, evenly_spaced
from cadon_viz.eval.landing_rates import OUTCOMES, LandingResult
from cadon_viz.model.context import (
    ObjectContext,
    clicked_object,
    context_match,
    target_context,
)
from cadon_viz.model.query import descriptor_at, squared_distance_image


def outcome(instance_id: int, objects: Mapping[int, ObjectInfo], clicked: ObjectInfo) -> str:
    """The :data:`~cadon_viz.eval.landing_rates.OUTCOMES` entry of a match that landed on
    ``instance_id``.

    Args:
        instance_id: Instance id under the match in the target's instance mask (0: none).
        objects: The target scene's objects by instance id.
        clicked: The object the click was on.
    """
    hit = objects.get(int(instance_id))
    if hit is None:
        return "background"
    if hit.distractor or hit.category is None:
        return "distractor"
    if hit.category != clicked.category:
        return "other_category"
    same = hit.object is not None and hit.object == clicked.object
    return "same_instance" if same else "same_category"


@dataclass(frozen=True)
class Click:
    """One click: a pixel of a single-object frame and the object under it.

    Attributes:
        training: The frame belongs to a training sequence (an extra click, not one of the
            held-out clicks that the main figures are taken over).
    """

    scene: str
    frame: int
    uv: tuple[int, int]
    clicked: ObjectInfo
    training: bool = False


@dataclass(frozen=True)
class Target:
    """One clutter frame: its instance mask, objects by instance id, the categories of the
    objects it shows, and the pixels above the table plane of its depth (None: unknown)."""

    scene: str
    frame: int
    instance_mask: np.ndarray
    objects: Mapping[int, ObjectInfo]
    shows: frozenset[str]
    above_table: np.ndarray | None = None

    @staticmethod
    def of(scene: str, frame: int, instance_mask: np.ndarray,
           objects: Mapping[int, ObjectInfo], above_table: np.ndarray | None = None) -> Target:
        """A target, with the categories of the objects visible in ``instance_mask``."""
        ids = set(np.unique(instance_mask).tolist())
        shows = frozenset(o.category for i, o in objects.items()
                          if i in ids and o.category and not o.distractor)
        return Target(scene, frame, instance_mask, objects, shows, above_table)


def main_object(scene: Scene) -> ObjectInfo | None:
    """The one labelled, non-distractor object of a single-object sequence (None if not one)."""
    objects = [o for o in scene.meta.objects if not o.distractor and o.category]
    return objects[0] if len(objects) == 1 else None


def _clicks_on(scenes: Sequence[Scene], frames_per_scene: int, clicks_per_frame: int,
               rng: np.random.Generator, frames: dict[tuple[str, int], Frame],
               training: bool = False) -> list[Click]:
    """Seeded clicks on the main object of ``scenes``' frames (adds the frames to ``frames``)."""
    clicks = []
    for scene in scenes:
        obj = main_object(scene)
        for frame in evenly_spaced(scene.frames, frames_per_scene):
            ids = frame.instance_mask()
            rows, cols = np.nonzero(ids == obj.instance_id)
            if rows.size == 0:
                continue
            frames[(scene.name, frame.index)] = frame
            for k in rng.choice(rows.size, min(clicks_per_frame, rows.size), replace=False):
                clicks.append(Click(scene.name, frame.index, (int(cols[k]), int(rows[k])), obj,
                                    training))
    return clicks


def sample_clicks(dataset: Dataset, frames_per_scene: int = 4, clicks_per_frame: int = 10,
                  seed: int = 0, training_sequences: int | None = 0
                  ) -> tuple[list[Click], list[Target], dict[tuple[str, int], Frame]]:
    """Seeded clicks on held-out single-object frames and the clutter frames to match into.

    Sources are the single-object test sequences (all single-object sequences when the
    dataset has no test split) with one labelled object; clicks are drawn from the pixels
    of that object's instance. Targets are the frames of the evaluation's multi-object scenes
    (``Dataset.evaluation_clutter``: the test split's, never training clutter). With
    ``training_sequences`` and a test split, clicks are also drawn (after the others, with
    their own seeded draw, so the held-out clicks stay the same) from that many training
    sequences, chosen by the seed (``None``: as many as the held-out sources); they carry
    ``Click.training``.

    Returns:
        ``(clicks, targets, frames)``, ``frames`` by ``(scene, index)`` for describing.

    Raises:
        ValueError: when the dataset has no usable source or no clutter frame.
    """
    rng = np.random.default_rng(seed)
    singles = [s for s in dataset.by_kind("single_object") if main_object(s) is not None]
    sources = [s for s in singles if s.meta.split == "test"] or singles
    clutter = dataset.evaluation_clutter()  # multi-object training scenes left out
    if not sources or not clutter:
        raise ValueError(f"{dataset.root}: needs single-object sequences with one labelled "
                         f"object and multi-object scenes (has {len(sources)} and "
                         f"{len(clutter)})")
    frames: dict[tuple[str, int], Frame] = {}
    clicks = _clicks_on(sources, frames_per_scene, clicks_per_frame, rng, frames)
    trained = [s for s in singles if s.meta.split == "train"] if sources is not singles else []
    wanted = len(sources) if training_sequences is None else training_sequences
    if wanted > 0 and trained:
        extra = np.random.default_rng([seed, 1])
        chosen = sorted(extra.choice(len(trained), min(wanted, len(trained)),
                                     replace=False))
        clicks += _clicks_on([trained[k] for k in chosen], frames_per_scene, clicks_per_frame,
                             extra, frames, training=True)
    targets = []
    for scene in clutter:
        objects = {o.instance_id: o for o in scene.meta.objects}
        for frame in evenly_spaced(scene.frames, frames_per_scene):
            frames[(scene.name, frame.index)] = frame
            targets.append(Target.of(scene.name, frame.index, frame.instance_mask(), objects,
                                     frame_above_table(frame)))
    return clicks, targets, frames


def nearest_pixel(squared: torch.Tensor, region: np.ndarray | None = None
                  ) -> tuple[int, int] | None:
    """``(u, v)`` of the smallest of ``(H, W)`` squared distances (the first on ties, as
    :func:`cadon_viz.model.query.best_match` picks it), searched within ``bool (H, W)``
    ``region`` if given; None for an empty region."""
    dist = squared.numpy()
    if region is not None:
        if not region.any():
            return None
        dist = np.where(region, dist, np.inf)
    flat = int(np.argmin(dist))
    return flat % dist.shape[1], flat // dist.shape[1]


def clicks_by_source(clicks: Sequence[Click]) -> dict[tuple[str, int], list[int]]:
    """The indices of ``clicks`` by their source frame ``(scene, frame)``, in click order."""
    out: dict[tuple[str, int], list[int]] = {}
    for i, c in enumerate(clicks):
        out.setdefault((c.scene, c.frame), []).append(i)
    return out


def landing(describe: Callable[[np.ndarray], torch.Tensor], name: str, clicks: list[Click],
            targets: list[Target], frames: Mapping[tuple[str, int], Frame],
            progress: Callable[[Iterable], Iterable] = iter,
            describe_clutter: Callable[[np.ndarray], torch.Tensor] | None = None,
            context: ObjectContext | None = None) -> LandingResult:
    """Matches every click into every target of its category and sorts where it landed,
    for the search over the whole target, over its object pixels (instance mask > 0) and
    over the pixels above the support plane of its depth (no ground truth).

    Args:
        describe: ``uint8 (H, W, 3)`` image -> ``(1, D, H, W)`` descriptors.
        name: The model's name.
        clicks, targets, frames: As :func:`sample_clicks` returns them.
        progress: Wraps the loop over source frames (e.g. a tqdm).
        describe_clutter: Describes the targets (clutter frames) instead of ``describe``.
        context: Search with the object context (:mod:`cadon_viz.model.context`), the
            clicked object's pixels taken above the table plane of the source frame's depth.
    """
    def desc(key, by=describe):
        return by(frames[key].rgb())[0].float().cpu()

    target_desc = [desc((t.scene, t.frame), describe_clutter or describe) for t in targets]
    on_objects = [np.asarray(t.instance_mask) > 0 for t in targets]
    above_table = [t.above_table if t.above_table is not None else
                   frame_above_table(frames[(t.scene, t.frame)]) for t in targets]
    out = np.full((len(clicks), len(targets)), -1, dtype=np.int8)
    masked, foreground = out.copy(), out.copy()
    by_source = clicks_by_source(clicks)
    for key in progress(list(by_source)):
        source = desc(key)
        contexts = (None if context is None else
                    _contexts(source, frames[key], target_desc, context))
        for i in by_source[key]:
            click = clicks[i]
            query = descriptor_at(source, click.uv)
            for j, target in enumerate(targets):
                if click.clicked.category not in target.shows:
                    continue
                squared = squared_distance_image(query, target_desc[j])
                for codes, region in ((out, None), (masked, on_objects[j]),
                                      (foreground, above_table[j])):
                    uv = (nearest_pixel(squared, region) if contexts is None else
                          context_match(squared.numpy(), contexts[j], context.weight,
                                        region))
                    if uv is not None:
                        landed = outcome(target.instance_mask[uv[1], uv[0]], target.objects,
                                         click.clicked)
                        codes[i, j] = OUTCOMES.index(landed)
    return LandingResult(name, out, masked, foreground)


def _contexts(source: torch.Tensor, frame: Frame, target_desc: Sequence[torch.Tensor],
              context: ObjectContext) -> list[np.ndarray]:
    """The context image of every target for the object above the table of one source frame
    (all of the frame's pixels with depth when no table is found)."""
    objects = clicked_object(source, frame_above_table(frame), context)
    return [target_context(desc, objects, context) for desc in target_desc]
