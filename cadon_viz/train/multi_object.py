"""Within-scene multi-view pairs of multi-object training scenes (DON's MULTI_OBJECT type).

With probability ``clutter.multi_object`` a training step's pairs are two frames of one
multi-object *training* scene (``kind: multi_object``, ``split: train``; ``cadon-viz
generate --train-clutter-scenes N`` records them) instead of the variant's own pairs:

* matches are pixels of A's objects (instance mask > 0) reprojected into B with depth and
  poses, kept only where B's depth confirms them (occlusion) and B shows an object there,
  exactly as for a single-object sequence (:func:`sample_correspondences`);
* object non-matches pair A's matched pixels with other object pixels of B (every object
  of the scene: the hard negatives within B), background non-matches with B's background
  (at ``clutter.background_margin``);
* nothing else: the class-aware terms of DON+Hard/Soft/GT need a single object per
  sequence, so a multi-object step carries DON's three terms only, for every variant.

The other steps are the variant's; among them, synthetic clutter pairs are drawn with the
share :func:`conditional_synthetic`, so that ``clutter.synthetic`` stays the share of *all*
pairs (``--clutter.synthetic 0.25 --clutter.multi-object 0.25``: Dense Object Nets' mix of
one half single-object, one quarter each synthetic and real multi-object pairs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from cadon_viz.data import Dataset, DatasetError, Scene
from cadon_viz.model.augment import augment_pairs
from cadon_viz.model.correspondences import Correspondences, sample_correspondences
from cadon_viz.train.config import ClutterConfig, TrainConfig
from cadon_viz.train.frames import FrameStore, PairSampler

DATA_TYPES = ("multi_object", "synthetic", "single_object")
"""The data types of a step's pairs, as :func:`data_type_shares` names them."""


def conditional_synthetic(clutter: ClutterConfig) -> float:
    """Share of synthetic clutter pairs among the pairs of the variant's own steps, so that
    ``clutter.synthetic`` is their share of all pairs (0 when no step is the variant's)."""
    rest = 1.0 - clutter.multi_object
    return 0.0 if rest <= 0 else min(1.0, clutter.synthetic / rest)


def data_type_shares(clutter: ClutterConfig) -> dict[str, float]:
    """The declared share of each data type (:data:`DATA_TYPES`) of all pairs."""
    return {"multi_object": clutter.multi_object, "synthetic": clutter.synthetic,
            "single_object": max(0.0, 1.0 - clutter.multi_object - clutter.synthetic)}


def multi_object_scenes(dataset: Dataset) -> list[Scene]:
    """The multi-object training scenes (:meth:`Dataset.training_clutter`).

    Raises:
        DatasetError: when there is none, saying how to record some.
    """
    scenes = dataset.training_clutter()
    if not scenes:
        raise DatasetError(dataset.root, "--clutter.multi-object needs multi-object scenes "
                                         "of the training split (kind multi_object, split "
                                         "train, in a dataset whose test scenes are marked "
                                         "split: test); `cadon-viz generate "
                                         "--train-clutter-scenes N` records them")
    return scenes


@dataclass(frozen=True)
class MultiObjectBatch:
    """Within-scene pairs of multi-object training scenes, augmented.

    Attributes:
        images_a: ``float (p, 3, H, W)`` in [0, 1]; ``images_b`` likewise.
        masks_a: ``bool (p, H, W)`` every object's pixels (instance mask > 0); ``masks_b`` too.
        corr: Matches on object pixels, object and background non-matches.
        frames: ``(scene, frame index A, frame index B)`` of each pair.
    """

    images_a: torch.Tensor
    masks_a: torch.Tensor
    images_b: torch.Tensor
    masks_b: torch.Tensor
    corr: Correspondences
    frames: tuple[tuple[str, int, int], ...]


class MultiObjectPairs:
    """Draws pairs of frames of one multi-object training scene whose cameras moved enough.

    Args:
        dataset: The opened dataset (its :func:`multi_object_scenes`).
        config: The run's configuration (resolution, sampling, augmentation).
    """

    def __init__(self, dataset: Dataset, config: TrainConfig):
        self.config = config
        self.scenes = multi_object_scenes(dataset)
        self.store = FrameStore(self.scenes, config.height, config.width,
                                config.max_cached_frames, instances=True)
        self.pairs = PairSampler(self.scenes, config.sampling.min_translation,
                                 config.sampling.min_rotation_deg, str(dataset.root))

    def sample(self, n: int, host: np.random.Generator, generator: torch.Generator,
               device: torch.device) -> MultiObjectBatch:
        """``n`` pairs: frames from ``host``, pixels and augmentation from ``generator``."""
        chosen = [self.pairs.sample(host) for _ in range(n)]
        a = self.store.batch([(s, i) for s, i, _ in chosen], device)
        b = self.store.batch([(s, j) for s, _, j in chosen], device)
        corr = sample_correspondences(
            a.depth, a.mask, a.K, a.T_world_camera, b.depth, b.mask, b.K, b.T_world_camera,
            self.config.sampling, generator,
        )
        images_a, images_b = a.rgb.float() / 255.0, b.rgb.float() / 255.0
        masks_a, masks_b = a.mask, b.mask
        if self.config.augment:
            images_a, masks_a, images_b, masks_b, corr = augment_pairs(
                images_a, masks_a, images_b, masks_b, corr, self.config.augmentation,
                generator,
            )
        frames = tuple((self.scenes[s].name, self.scenes[s].frames[i].index,
                        self.scenes[s].frames[j].index) for s, i, j in chosen)
        return MultiObjectBatch(images_a, masks_a, images_b, masks_b, corr, frames)
