"""The class-aware training variants: DON+Hard, DON+Soft and their ground-truth twins.

All four reuse the plain DON sampler for same-sequence pairs and add non-match
terms between images of *different* sequences:

* ``don-hard``: a projection net trained on graph triplets, then K-means of its
  node embeddings into K classes. Each batch element is, with probability 1/2,
  a same-sequence pair (matches + non-matches) or a different-sequence pair
  (object-object non-matches only); a different-sequence pair whose classes
  agree is skipped and replaced by a same-sequence pair.
* ``don-gt``: the same with ground-truth categories as classes.
* ``don-soft``: anchor frames A, P of one sequence and a frame N of a negative
  sequence drawn from the graph; loss ``L_match(A,P) + L_nonmatch(A,P) +
  c * L_nonmatch(A,N)`` with ``c`` the draw's weight: the confidence of the pair for a
  complement draw, or 1 when the negative was drawn in proportion to a power of the
  confidence (then the confidence enters through the draw, see ``graph/walks.py``).
* ``don-soft-gt``: negatives drawn uniformly from the sequences of another ground-truth
  category, ``c = 1``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch

from cadon_viz.model.augment import augment_images
from cadon_viz.model.correspondences import PixelPairs
from cadon_viz.model.loss import PairTerm
from cadon_viz.train.variants import (
    Batch,
    DonSampler,
    StepRandom,
    Variant,
    VariantContext,
    don_terms,
)

log = logging.getLogger(__name__)


def object_pixel_pairs(
    masks_a: torch.Tensor, masks_b: torch.Tensor, n: int, generator: torch.Generator | None
) -> PixelPairs:
    """``n`` random (object pixel of A, object pixel of B) pairs per image pair.

    Image pairs where either mask is empty contribute nothing.

    Args:
        masks_a: ``bool (p, H, W)``.
        masks_b: ``bool (p, H, W)``.
        n: Pairs per image pair.
        generator: Random generator on the masks' device.
    """
    p, height, width = masks_a.shape
    device = masks_a.device

    def draw(masks: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        w = masks.reshape(p, -1).float()
        ok = w.sum(1) > 0
        w = torch.where(ok[:, None], w, torch.ones_like(w))
        flat = torch.multinomial(w, n, replacement=True, generator=generator)
        uv = torch.stack([flat % width, flat // width], dim=-1).float()
        return uv, ok

    uv_a, ok_a = draw(masks_a)
    uv_b, ok_b = draw(masks_b)
    pair = torch.arange(p, device=device)[:, None].expand(p, n)
    keep = (ok_a & ok_b)[:, None].expand(p, n)
    return PixelPairs(uv_a[keep].reshape(-1, 2), uv_b[keep].reshape(-1, 2), pair[keep])


def _keep_pairs(pairs: PixelPairs, allowed: torch.Tensor) -> PixelPairs:
    return pairs.select(allowed[pairs.pair])


@dataclass(frozen=True)
class SequenceClasses:
    """A class per training sequence and where it came from (for logs and tests)."""

    classes: np.ndarray  # (n_scenes,) int64
    source: str  # "graph" or "ground truth"
    graph: object | None = None  # the SimilarityGraph they came from


def ground_truth_classes(scenes) -> SequenceClasses:
    """Category labels from scene.yaml as integer classes; a distractor's sequence
    (``generate --distractor-sequences``: no category) is a class of its own object.

    Raises:
        ValueError: naming the first sequence without a category that is no distractor.
    """
    names = []
    for s in scenes:
        objects = s.meta.objects
        if objects and objects[0].category is None and objects[0].distractor:
            names.append(f"distractor:{objects[0].object}")
            continue
        if not objects or objects[0].category is None:
            raise ValueError(f"{s.path}: the ground-truth variants need a category in scene.yaml")
        names.append(objects[0].category)
    codes = {n: i for i, n in enumerate(sorted(set(names)))}
    return SequenceClasses(np.array([codes[n] for n in names], dtype=np.int64), "ground truth")


class HardSampler(DonSampler):
    """DON+Hard / DON+GT: same-sequence pairs, and different-class pairs as non-matches.

    Args:
        context: Dataset, configuration and device.
        classes: ``classes(scenes)``: one class per training sequence (``self.scenes`` order).
    """

    def __init__(self, context: VariantContext, classes):
        super().__init__(context)
        found = classes(self.scenes)
        self.classes, self.graph = found.classes, found.graph
        if len(self.classes) != len(self.scenes):
            raise ValueError(f"{len(self.classes)} classes for {len(self.scenes)} sequences")
        self.cross_pairs = context.config.sampling.num_nonmatch_object

    def pasted_weight(self, anchor: int, donor: int) -> float:
        """A pasted object is a non-match of the anchor's when their classes differ."""
        return float(self.classes[anchor] != self.classes[donor])

    def sample(self, step: int, random: StepRandom) -> Batch:
        chosen = self.draw_pairs(random)  # same-sequence pairs, one per element
        n_scenes = len(self.scenes)
        cross = np.zeros(len(chosen), dtype=bool)
        keys_b, skipped = [], 0
        for k, (s, _, j) in enumerate(chosen):
            if n_scenes > 1 and random.host.random() < 0.5:
                other = int(random.host.integers(n_scenes - 1))
                other += other >= s  # uniform over the other sequences
                if self.classes[other] != self.classes[s]:
                    cross[k] = True
                    keys_b.append((other, int(random.host.integers(self.frames_per_scene[other]))))
                    continue
                skipped += 1
            keys_b.append((s, j))
        # correspondences of cross pairs are dropped below (their poses do not relate)
        images_a, masks_a, images_b, masks_b, corr = self.load_pairs(
            [(s, i) for s, i, _ in chosen], keys_b, random
        )
        same = torch.as_tensor(~cross, device=self.device)
        p = len(chosen)
        terms = tuple(_filter_terms(don_terms(corr, self.background_margin, self.loss), same))
        across = object_pixel_pairs(masks_a, masks_b, self.cross_pairs, random.device)
        across = _keep_pairs(across, torch.as_tensor(cross, device=self.device))
        terms += (PairTerm("nonmatch_cross_class", "nonmatch", across.pair, across.uv_a,
                           across.pair + p, across.uv_b),)
        info = {
            "frames": [(self.scenes[s].name, self.scenes[keys_b[k][0]].name)
                       for k, (s, _, _) in enumerate(chosen)],
            "cross_class": cross.tolist(),
            "skipped_same_class": skipped,
        }
        return Batch(torch.cat([images_a, images_b]), torch.cat([masks_a, masks_b]), terms, info)


def _filter_terms(terms: tuple[PairTerm, ...], allowed: torch.Tensor):
    """Keeps the pixel pairs of terms whose image pair (``index_a < p``) is allowed."""
    for t in terms:
        keep = allowed[t.index_a]
        yield replace(t, index_a=t.index_a[keep], uv_a=t.uv_a[keep], index_b=t.index_b[keep],
                      uv_b=t.uv_b[keep], weight=None if t.weight is None else t.weight[keep])


def soft_scale(step: int, weight: float, warmup: int) -> float:
    """The cross-sequence term's scale at 0-based ``step``: a linear ramp over ``warmup``
    steps from ``weight / warmup`` up to ``weight``, then ``weight``."""
    if warmup <= 0:
        return weight
    return weight * min(1.0, (step + 1) / warmup)


class SoftSampler(DonSampler):
    """DON+Soft / DON+Soft+GT: triplets (A, P same sequence; N negative) weighted by ``c``.

    Args:
        context: Dataset, configuration and device.
        negative: ``negative(scenes)`` returning ``draw(anchor, rng) -> (sequence, c)``: the
            negative sequence of an anchor sequence and its weight.
    """

    def __init__(self, context: VariantContext, negative):
        super().__init__(context)
        self.negative = negative(self.scenes)
        self.graph = getattr(self.negative, "graph", None)
        self.negative_pairs = context.config.sampling.num_nonmatch_object
        aware = context.config.class_aware
        self.negative_scale, self.warmup = aware.soft_weight, aware.soft_warmup
        self.negative_normalise = aware.soft_normalise
        self.soft_margin = aware.soft_margin
        self.separate_negatives = aware.separate_negatives
        if self.separate_negatives and context.world_size > 1:
            raise ValueError("class_aware.separate_negatives needs a single training process "
                             "(two forward passes per step do not suit DistributedDataParallel)")

    def pasted_weight(self, anchor: int, donor: int) -> float:
        """A pasted object's weight as a non-match: the negative rule's ``c`` of the pair."""
        return float(self.negative.pasted_weight(anchor, donor))

    def sample(self, step: int, random: StepRandom) -> Batch:
        chosen = self.draw_pairs(random)
        negatives = [self.negative(s, random.host) for s, _, _ in chosen]
        keys_n = [(n, int(random.host.integers(self.frames_per_scene[n]))) for n, _ in negatives]
        weights = np.array([c for _, c in negatives], dtype=np.float32)
        images_a, masks_a, images_b, masks_b, corr = self.load_pairs(
            [(s, i) for s, i, _ in chosen], [(s, j) for s, _, j in chosen], random
        )
        q = self.store.batch(keys_n, self.device)
        images_n, masks_n = q.rgb.float() / 255.0, q.mask
        if self.config.augment:
            images_n, masks_n, _ = augment_images(images_n, masks_n, self.config.augmentation,
                                                  random.device)
        p = len(chosen)
        pairs = object_pixel_pairs(masks_a, masks_n, self.negative_pairs, random.device)
        w = torch.as_tensor(weights, device=self.device)[pairs.pair]
        negative = PairTerm("nonmatch_negative", "nonmatch", pairs.pair, pairs.uv_a,
                            pairs.pair + 2 * p, pairs.uv_b, weight=w,
                            scale=soft_scale(step, self.negative_scale, self.warmup),
                            normalise=self.negative_normalise, margin=self.soft_margin)
        info = {
            "frames": [(self.scenes[s].name, self.scenes[n].name) for (s, _, _), (n, _) in
                       zip(chosen, negatives, strict=True)],
            "negative_weight": weights.tolist(),
        }
        groups = (2 * p, p) if self.separate_negatives else None
        terms = (*don_terms(corr, self.background_margin, self.loss, self.soft_margin),
                 negative)
        return Batch(torch.cat([images_a, images_b, images_n]),
                     torch.cat([masks_a, masks_b, masks_n]), terms, info, groups)


# --------------------------------------------------------------------------- factories


def _graph(context: VariantContext, scenes, features: bool = False):
    from cadon_viz.train.graph_setup import training_graph

    out = getattr(context, "out", None)
    save_to = Path(out) / "graph.npz" if out is not None and context.rank == 0 else None
    return training_graph(scenes, context.config.class_aware, context.config.graph,
                          context.config.seed, save_to, features=features)


def hard_classes(setup, config, seed: int) -> np.ndarray:
    """DON+Hard's class of each training sequence: a projection net trained on the graph's
    triplets embeds the frame features (a loaded graph without them: its local centroids),
    then K-means forms ``config.classes`` classes of the nodes.

    Args:
        setup: The run's :class:`~cadon_viz.train.graph_setup.TrainingGraph`.
        config: The run's ``ClassAwareConfig``.
        seed: Seed of the projection net and K-means.
    """
    from cadon_viz.graph.classes import kmeans_classes
    from cadon_viz.graph.projection import train_projection

    graph = setup.graph
    if setup.features is not None:
        features, sequence = setup.features.features, setup.features.sequence
    else:  # a loaded graph keeps its local centroids: one feature row per centroid
        features = graph.local_centroids.reshape(-1, graph.local_centroids.shape[-1])
        counts = graph.local_counts
        valid = (np.arange(graph.local_centroids.shape[1])[None, :] < counts[:, None]).ravel()
        sequence = np.repeat(np.arange(len(graph.names)), graph.local_centroids.shape[1])
        features, sequence = features[valid], sequence[valid]
    result = train_projection(features, graph, sequence, steps=config.projection_steps,
                              seed=seed, own_positive=config.own_positive)
    node_classes = kmeans_classes(result.node_embeddings, config.classes, seed=seed)
    return node_classes[setup.node_of_scene].astype(np.int64)


def graph_classes(context: VariantContext, scenes) -> SequenceClasses:
    """DON+Hard's classes (:func:`hard_classes`) on the run's graph."""
    setup = _graph(context, scenes, features=True)
    classes = hard_classes(setup, context.config.class_aware, context.config.seed)
    log.info("DON+Hard: %d classes over %d sequences: %s", len(set(classes.tolist())),
             len(scenes), np.bincount(classes).tolist())
    return SequenceClasses(classes, "graph", setup.graph)


def graph_negatives(context: VariantContext, scenes):
    """DON+Soft's negative draw from the graph's walker, with the draw's loss weight.

    The walker's settings (``class_aware.graph``: the share ``walk_p`` of similar-walk
    negatives, the dissimilar rule and its power) decide the draw; the weight is ``c`` for a
    walked node or a complement draw and 1 for a confidence draw (see ``graph/walks.py``).
    """
    setup = _graph(context, scenes)
    walker = setup.graph.walker()

    def negative(scene: int, rng: np.random.Generator) -> tuple[int, float]:
        anchor = int(setup.node_of_scene[scene])
        for _ in range(32):  # nodes outside the training set, or the anchor itself, redraw
            drawn = walker.sample(anchor, rng)
            other = int(setup.scene_of_node[drawn.node])
            if other >= 0 and other != scene:
                return other, drawn.confidence
        return scene, 0.0

    def pasted_weight(scene: int, donor: int) -> float:
        return float(setup.graph.confidence[setup.node_of_scene[scene],
                                            setup.node_of_scene[donor]])

    negative.graph = setup.graph  # type: ignore[attr-defined]  (logged by the loop)
    negative.pasted_weight = pasted_weight  # type: ignore[attr-defined]  (synthetic clutter)
    return negative


def ground_truth_negatives(scenes):
    """DON+Soft+GT's negative draw: uniform over the sequences of another category, c = 1.

    Every triplet's third image is then another category's, as the graph's draw makes it for
    DON+Soft most of the time; a draw over all other sequences would put an image with no
    loss term on it (c = 0, same category) into about half of the steps. With a single
    category there is no negative: the anchor's own sequence with c = 0.
    """
    classes = ground_truth_classes(scenes).classes
    others = [np.flatnonzero(classes != c) for c in classes]

    def negative(scene: int, rng: np.random.Generator) -> tuple[int, float]:
        if len(others[scene]) == 0:
            return scene, 0.0
        return int(others[scene][rng.integers(len(others[scene]))]), 1.0

    negative.pasted_weight = (  # type: ignore[attr-defined]  (synthetic clutter)
        lambda scene, donor: float(classes[scene] != classes[donor]))
    return negative


def make_hard(context: VariantContext) -> Variant:
    return HardSampler(context, lambda scenes: graph_classes(context, scenes))


def make_gt(context: VariantContext) -> Variant:
    return HardSampler(context, ground_truth_classes)


def make_soft(context: VariantContext) -> Variant:
    return SoftSampler(context, lambda scenes: graph_negatives(context, scenes))


def make_soft_gt(context: VariantContext) -> Variant:
    return SoftSampler(context, ground_truth_negatives)
