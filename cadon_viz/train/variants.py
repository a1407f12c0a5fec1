"""Training variants: each is a sampler of batches for the one training loop.

A variant turns a step's random numbers into a :class:`Batch`: a stack of
images plus loss terms over pixel pairs of those images (matches, non-matches,
optionally weighted). The loop runs the network once over ``batch.images`` and
sums the terms, so a new variant only decides *which pixels* to pull together
or push apart. Register one under a new name (see docs/training.md)::

    @register_variant("don-matches-only")
    def make_matches_only(context: VariantContext) -> Variant:
        return MatchesOnly(context)

The built-in variants are the entries of :data:`VARIANTS`, each a ``"module:function"``
imported on first use. ``don`` (plain Dense Object Nets) is defined here; the class-aware
variants (don-hard, don-soft, don-gt, don-soft-gt), in ``class_aware.py``, which builds on
this module, add extra ``nonmatch`` terms between images of different objects, with a
confidence as the term's weight.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from cadon_viz.data import Dataset, DatasetError, Scene
from cadon_viz.model.augment import augment_pairs
from cadon_viz.model.correspondences import Correspondences, PixelPairs, sample_correspondences
from cadon_viz.model.loss import LossConfig, PairTerm
from cadon_viz.registry import LazyRegistry
from cadon_viz.train.clutter import ClutterPairs, clutter_pairs
from cadon_viz.train.config import TrainConfig
from cadon_viz.train.frames import FrameStore, PairSampler
from cadon_viz.train.multi_object import (
    MultiObjectBatch,
    MultiObjectPairs,
    conditional_synthetic,
)


@dataclass(frozen=True)
class StepRandom:
    """A step's random sources: host-side choices and a generator on the training device."""

    host: np.random.Generator
    device: torch.Generator


def step_random(seed: int, step: int, rank: int, device: torch.device) -> StepRandom:
    """Random sources that depend only on ``(seed, step, rank)``, so a resumed run
    draws exactly what an uninterrupted one would have."""
    host = np.random.default_rng([seed, rank, step])
    gen = torch.Generator(device=device)
    gen.manual_seed(int(host.integers(2**62)))
    return StepRandom(host, gen)


@dataclass(frozen=True)
class Batch:
    """One training step's input.

    Attributes:
        images: ``float (N, 3, H, W)`` RGB in [0, 1] on the training device.
        masks: ``bool (N, H, W)`` object masks (for logging).
        terms: Loss terms over pixels of ``images``.
        info: Free-form description for logs (e.g. which frames).
        groups: Sizes of consecutive image groups the network sees in separate forward
            passes (so BatchNorm takes its statistics per group), or ``None`` for one pass.
    """

    images: torch.Tensor
    masks: torch.Tensor
    terms: tuple[PairTerm, ...]
    info: dict[str, Any] = field(default_factory=dict)
    groups: tuple[int, ...] | None = None


class Variant(Protocol):
    """A sampler of training batches."""

    def sample(self, step: int, random: StepRandom) -> Batch: ...


@dataclass(frozen=True)
class VariantContext:
    """What a variant may build itself from.

    Attributes:
        dataset: The opened dataset.
        config: The training configuration.
        device: Training device of this process.
        rank: Process rank (0 alone).
        world_size: Number of processes.
        out: The run folder (variants keep what they build there, e.g. graph.npz).
    """

    dataset: Dataset
    config: TrainConfig
    device: torch.device
    rank: int = 0
    world_size: int = 1
    out: Path | None = None


VariantFactory = Callable[[VariantContext], Variant]

VARIANTS: LazyRegistry[VariantFactory] = LazyRegistry("training variant", {
    "don": "cadon_viz.train.variants:make_don",
    "don-hard": "cadon_viz.train.class_aware:make_hard",
    "don-soft": "cadon_viz.train.class_aware:make_soft",
    "don-gt": "cadon_viz.train.class_aware:make_gt",
    "don-soft-gt": "cadon_viz.train.class_aware:make_soft_gt",
})
"""Every training variant: name -> factory, the built-in ones as ``"module:function"``
imported on first use (so this module names the class-aware ones without importing
``class_aware.py``, which builds on it). ``cadon-viz train --variant`` offers these names."""


def register_variant(name: str) -> Callable[[VariantFactory], VariantFactory]:
    """Decorator registering a variant factory under ``name``.

    Raises:
        ValueError: when ``name`` is registered already.
    """
    return VARIANTS.register(name)


def variant_names() -> list[str]:
    return sorted(VARIANTS)


def make_variant(name: str, context: VariantContext) -> Variant:
    """Builds the registered variant ``name``; with ``clutter.multi_object`` > 0, inside a
    :class:`MultiObjectMix` (whose own steps draw synthetic clutter pairs with the share
    that keeps ``clutter.synthetic`` the share of all pairs)."""
    if name not in VARIANTS:
        raise ValueError(f"unknown training variant {name!r}; known: {', '.join(variant_names())}")
    clutter = context.config.clutter
    if clutter.multi_object <= 0:
        return VARIANTS.get(name)(context)
    own = replace(context.config, clutter=replace(
        clutter, synthetic=conditional_synthetic(clutter), multi_object=0.0))
    return MultiObjectMix(VARIANTS.get(name)(replace(context, config=own)), context)


# --------------------------------------------------------------------------- don


def _term(name: str, kind: str, pairs: PixelPairs, num_pairs: int) -> PairTerm:
    return PairTerm(name, kind, pairs.pair, pairs.uv_a, pairs.pair + num_pairs, pairs.uv_b)


def don_terms(corr: Correspondences, background_margin: float | None = None,
              loss: LossConfig | None = None,
              pasted_margin: float | None = None) -> tuple[PairTerm, ...]:
    """The three Dense Object Nets terms for images stacked as ``[A_0..A_p, B_0..B_p]``,
    plus the weighted pasted-object non-matches of a synthetic clutter batch.

    Args:
        corr: The batch's correspondences.
        background_margin: Margin of the background term (None: the run's margin).
        loss: The match loss (None: L2; or the distributional softmax over B).
        pasted_margin: Margin of the pasted-object term (None: the run's margin).
    """
    p = corr.num_pairs
    match = _term("match", "match", corr.matches, p)
    if loss is not None and loss.match == "softmax":
        match = replace(match, kind="softmax", temperature=loss.temperature)
    terms = (
        match,
        _term("nonmatch_object", "nonmatch", corr.nonmatch_object, p),
        replace(_term("nonmatch_background", "nonmatch", corr.nonmatch_background, p),
                margin=background_margin),
    )
    if corr.nonmatch_pasted is not None:
        terms += (replace(_term("nonmatch_pasted", "nonmatch", corr.nonmatch_pasted, p),
                          weight=corr.pasted_weight, margin=pasted_margin),)
    return terms


def training_scenes(dataset: Dataset) -> list[Scene]:
    """The training-split single-object sequences; every scene if there are no sequences.

    Raises:
        DatasetError: when every sequence is held out (``split: test``) or has no frame.
    """
    if not dataset.by_kind("single_object"):
        return list(dataset.scenes)
    train = dataset.training_sequences()
    if not train:
        raise DatasetError(dataset.root, _no_training_reason(dataset))
    return train


def _no_training_reason(dataset: Dataset) -> str:
    """Why a dataset with single-object sequences has none to train on."""
    in_train = [s for s in dataset.by_kind("single_object") if s.meta.split == "train"]
    if not in_train:
        return "every single-object sequence is in the test split; nothing to train on"
    names = ", ".join(s.name for s in in_train[:3]) + (", ..." if len(in_train) > 3 else "")
    return (f"no training sequence has a frame (pose_data.yaml lists none in {names}); "
            f"nothing to train on")


class DonSampler:
    """Plain Dense Object Nets: pairs of frames of one sequence, correspondences from
    depth and poses, independent augmentation of both images.

    Args:
        context: Dataset, configuration and device.
    """

    def __init__(self, context: VariantContext):
        cfg = context.config
        self.config = cfg
        self.device = context.device
        self.scenes = training_scenes(context.dataset)
        self.store = FrameStore(self.scenes, cfg.height, cfg.width, cfg.max_cached_frames)
        self.pairs = PairSampler(
            self.scenes, cfg.sampling.min_translation, cfg.sampling.min_rotation_deg,
            str(context.dataset.root),
        )
        self.frames_per_scene = np.array([len(s.frames) for s in self.scenes])
        self.background_margin = cfg.clutter.background_margin
        self.loss = cfg.loss
        self.last_clutter: ClutterPairs | None = None  # the last synthetic clutter batch

    def pasted_weight(self, anchor: int, donor: int) -> float:
        """Weight of a pasted object of sequence ``donor`` as a non-match of ``anchor``'s
        object: plain DON takes every other object as different (1)."""
        return 1.0

    def draw_pairs(self, random: StepRandom) -> list[tuple[int, int, int]]:
        return [self.pairs.sample(random.host) for _ in range(self.config.batch_size)]

    def load_pairs(
        self, keys_a: list[tuple[int, int]], keys_b: list[tuple[int, int]], random: StepRandom
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, Correspondences]:
        """Frames ``(scene, position)`` as image pairs with their correspondences, augmented.

        Returns:
            ``(images_a, masks_a, images_b, masks_b, corr)``; images float in [0, 1].
        """
        a = self.store.batch(keys_a, self.device)
        b = self.store.batch(keys_b, self.device)
        if self.config.clutter.synthetic > 0:
            out = clutter_pairs(self.store, self.frames_per_scene, self.config, a, b,
                                [s for s, _ in keys_a], self.pasted_weight, random.host,
                                random.device)
            self.last_clutter = out
            return out.images_a, out.masks_a, out.images_b, out.masks_b, out.corr
        corr = sample_correspondences(
            a.depth, a.mask, a.K, a.T_world_camera, b.depth, b.mask, b.K, b.T_world_camera,
            self.config.sampling, random.device,
        )
        images_a, images_b = a.rgb.float() / 255.0, b.rgb.float() / 255.0
        masks_a, masks_b = a.mask, b.mask
        if self.config.augment:
            images_a, masks_a, images_b, masks_b, corr = augment_pairs(
                images_a, masks_a, images_b, masks_b, corr, self.config.augmentation,
                random.device,
            )
        return images_a, masks_a, images_b, masks_b, corr

    def sample(self, step: int, random: StepRandom) -> Batch:
        chosen = self.draw_pairs(random)
        images_a, masks_a, images_b, masks_b, corr = self.load_pairs(
            [(s, i) for s, i, _ in chosen], [(s, j) for s, _, j in chosen], random
        )
        info = {
            "frames": [
                (self.scenes[s].name, self.scenes[s].frames[i].index,
                 self.scenes[s].frames[j].index) for s, i, j in chosen
            ],
            "num_matches": len(corr.matches),
            "synthetic_clutter": [] if self.last_clutter is None
            else self.last_clutter.synthetic.tolist(),
        }
        return Batch(
            images=torch.cat([images_a, images_b]),
            masks=torch.cat([masks_a, masks_b]),
            terms=don_terms(corr, self.background_margin, self.loss),
            info=info,
        )


def make_don(context: VariantContext) -> Variant:
    """The ``don`` variant: a :class:`DonSampler`."""
    return DonSampler(context)


# --------------------------------------------------------------------------- multi-object


class MultiObjectMix:
    """A variant whose steps are, with probability ``clutter.multi_object``, within-scene
    pairs of multi-object training scenes with DON's three terms (for every variant: the
    class-aware terms need one object per sequence), and the variant's own otherwise.

    Every other attribute is the variant's (``graph``, ``scenes``, ``last_clutter``...).
    ``Batch.info["data_type"]`` names the step's type: ``multi_object`` or ``variant``;
    ``last_multi_object`` keeps the last multi-object step's pairs.

    Args:
        variant: The variant's sampler.
        context: Dataset, configuration (the run's, as recorded) and device.
    """

    def __init__(self, variant: Variant, context: VariantContext):
        self.variant = variant
        cfg = context.config
        self.share = cfg.clutter.multi_object
        self.background_margin = cfg.clutter.background_margin
        self.loss = cfg.loss
        self.batch_size = cfg.batch_size
        self.device = context.device
        self.multi = MultiObjectPairs(context.dataset, cfg)
        self.last_multi_object: MultiObjectBatch | None = None  # the last multi-object step

    def __getattr__(self, name: str) -> Any:
        variant = self.__dict__.get("variant")
        if variant is None:
            raise AttributeError(name)
        return getattr(variant, name)

    def sample(self, step: int, random: StepRandom) -> Batch:
        if random.host.random() >= self.share:
            batch = self.variant.sample(step, random)
            return replace(batch, info=batch.info | {"data_type": "variant"})
        out = self.multi.sample(self.batch_size, random.host, random.device, self.device)
        self.last_multi_object = out
        return Batch(
            images=torch.cat([out.images_a, out.images_b]),
            masks=torch.cat([out.masks_a, out.masks_b]),
            terms=don_terms(out.corr, self.background_margin, self.loss),
            info={"data_type": "multi_object", "frames": list(out.frames),
                  "num_matches": len(out.corr.matches)},
        )
