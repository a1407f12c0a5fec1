"""The training configuration: one frozen dataclass, read from the command line by tyro.

Defaults follow the paper: 3,500 iterations, Adam at lr 1e-4 decayed by 0.9
every 250 steps, weight decay 1e-4, D = 5, margin M = 0.5.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from cadon_viz.errors import OptionError, at_least
from cadon_viz.graph.config import GraphConfig
from cadon_viz.model.augment import AugmentConfig
from cadon_viz.model.correspondences import SamplingConfig
from cadon_viz.model.loss import LossConfig
from cadon_viz.model.network import NetworkConfig


@dataclass(frozen=True)
class ClutterConfig:
    """Self-supervised clutter in training: synthetic multi-object pairs and the background term.

    A step's pair is, with probability ``synthetic``, a *synthetic clutter* pair: masked
    objects cut from frames of other training sequences (their capture masks) are pasted
    over one or both images, at a random shift. Matches hidden under a pasted object are
    dropped; pixels of pasted objects in B are non-matches of A's object, weighted per
    variant (1 for DON, by class for DON+Hard, by the graph's confidence ``c`` for
    DON+Soft, by category for the +GT variants).

    A step is, with probability ``multi_object``, a batch of *within-scene* pairs: two
    frames of one multi-object training scene (``split: train``), matched by depth and
    poses on object pixels, with DON's terms only (Dense Object Nets' MULTI_OBJECT type;
    ``cadon_viz/train/multi_object.py``).

    Attributes:
        synthetic: Share of pairs that are synthetic clutter pairs (0: the paper's DON).
        multi_object: Share of pairs that are within-scene pairs of multi-object training
            scenes (0: none; ``synthetic + multi_object`` at most 1).
        objects: Most objects pasted into an image (1 to ``objects`` drawn uniformly).
        into: ``b`` pastes into the target image only, ``both`` into A and B.
        pasted_nonmatches: Non-matches per pair between A's object and pasted objects in B.
        background_margin: Hinge margin of the background non-match term (None: ``margin``;
            Dense Object Nets' multi-object configurations use 2.0).
    """

    synthetic: float = 0.0
    multi_object: float = 0.0
    objects: int = 2
    into: Literal["b", "both"] = "both"
    pasted_nonmatches: int = 3000
    background_margin: float | None = None

    def __post_init__(self) -> None:
        if not 0.0 <= self.synthetic <= 1.0:
            raise OptionError("--clutter.synthetic", f"must lie in [0, 1], got {self.synthetic}")
        if not 0.0 <= self.multi_object <= 1.0:
            raise OptionError("--clutter.multi-object",
                              f"must lie in [0, 1], got {self.multi_object}")
        if self.synthetic + self.multi_object > 1.0 + 1e-9:
            raise OptionError("--clutter.multi-object",
                              f"and --clutter.synthetic are shares of all pairs and sum to "
                              f"at most 1, got {self.multi_object} + {self.synthetic}")
        at_least("--clutter.objects", self.objects, 1)
        at_least("--clutter.pasted-nonmatches", self.pasted_nonmatches, 0)
        if self.background_margin is not None and not self.background_margin > 0:
            raise OptionError("--clutter.background-margin",
                              f"must be positive, got {self.background_margin}")


@dataclass(frozen=True)
class ClassAwareConfig:
    """Settings of the class-aware variants (ignored by ``don``).

    Attributes:
        featuriser: Frame featuriser of the similarity graph (see ``cadon-viz graph --help``).
        featuriser_weights: Weights file for featurisers that take one.
        max_frames: Frames featurised per sequence (evenly spread).
        classes: K, the number of classes DON+Hard's K-means forms (the protocol uses the
            number of categories).
        projection_steps: Training steps of DON+Hard's projection net.
        own_positive: Share of DON+Hard's projection-net triplets whose positive is another
            frame of the anchor's own sequence (the rest walk the graph).
        soft_weight: Scale of DON+Soft's cross-sequence term ``c L_nonmatch(A, N)`` against
            the DON terms (the paper's loss: 1).
        separate_negatives: Run DON+Soft's negative images through the network in a pass of
            their own, so BatchNorm's statistics of the anchor pair are those of plain DON.
        soft_normalise: What DON+Soft's cross-sequence hinge divides by: ``hard`` (the
            paper's: its hard pairs, so it keeps full strength while any pair is inside the
            margin) or ``all`` (all its pairs, so it fades as the objects separate).
        soft_warmup: Steps over which DON+Soft's cross-sequence term ramps linearly from 0
            to ``soft_weight`` (0: full weight from the first step).
        soft_margin: Hinge margin of the terms DON+Soft weights by ``c``: the cross-sequence
            term and, in synthetic clutter pairs, the pasted-object non-matches (None: the
            run's ``margin``, the paper's). Meant to exceed the drift of a point's descriptor
            in clutter, so that other classes stay farther from a query than its match.
        graph: The similarity graph's build and walk parameters (lambda, N_l, N_g, the W+
            kind, the walk's p and length, the negative draw); the seed is the run's.
    """

    featuriser: str = "shape-colour"
    featuriser_weights: Path | None = None
    max_frames: int | None = 50
    classes: int = 2
    projection_steps: int = 500
    own_positive: float = 0.5
    soft_weight: float = 1.0
    separate_negatives: bool = False
    soft_normalise: Literal["hard", "all"] = "hard"
    soft_warmup: int = 0
    soft_margin: float | None = None
    graph: GraphConfig = field(default_factory=GraphConfig)

    def __post_init__(self) -> None:
        if self.classes < 1:
            raise ValueError(f"class_aware.classes must be >= 1, got {self.classes}")
        if self.projection_steps < 1:
            raise ValueError(
                f"class_aware.projection_steps must be >= 1, got {self.projection_steps}")
        if not 0.0 <= self.own_positive <= 1.0:
            raise ValueError(f"class_aware.own_positive must lie in [0, 1], got "
                             f"{self.own_positive}")
        if not self.soft_weight >= 0:
            raise ValueError(f"class_aware.soft_weight must be >= 0, got {self.soft_weight}")
        if self.soft_normalise not in ("hard", "all"):
            raise ValueError(f"class_aware.soft_normalise must be 'hard' or 'all', got "
                             f"{self.soft_normalise!r}")
        if self.soft_warmup < 0:
            raise ValueError(f"class_aware.soft_warmup must be >= 0, got {self.soft_warmup}")
        if self.soft_margin is not None and not self.soft_margin > 0:
            raise ValueError(f"class_aware.soft_margin must be positive, got {self.soft_margin}")
        if self.max_frames is not None and self.max_frames < 1:
            raise ValueError(f"class_aware.max_frames must be >= 1, got {self.max_frames}")


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run depends on.

    Attributes:
        iterations: Optimizer steps in total (a resumed run continues to this).
        batch_size: Image pairs per step and per process.
        lr: Adam learning rate.
        lr_decay: Multiplier of the learning rate every ``lr_decay_every`` steps.
        lr_decay_every: Steps between learning-rate decays.
        weight_decay: Adam weight decay.
        margin: Non-match hinge margin ``M``.
        height: Training image height in pixels (None: the dataset's own).
        width: Training image width in pixels (None: the dataset's own).
        augment: Apply the augmentations in ``augmentation``.
        seed: Seed of initialisation and of every step's sampling.
        device: ``cpu``, ``cuda``, ``cuda:1``... (None: CUDA when available).
        checkpoint_every: Steps between checkpoints.
        keep_checkpoints: Checkpoints kept on disk.
        log_every: Steps between loss logs (progress bar and Rerun).
        image_log_every: Steps between descriptor-image logs to Rerun.
        max_cached_frames: Frames kept decoded in memory.
        graph: Similarity graph used by the class-aware variants (ignored by ``don``); built
            from the training sequences and kept as ``graph.npz`` in the run when not given.
        init_from: A trained model (file, stem or run folder) whose network weights the run
            starts from instead of random or ImageNet ones; the optimizer, schedule and
            step count start afresh, the network options must match its, the image size
            may differ (:mod:`cadon_viz.train.init_weights`).
        class_aware: Featuriser, K and walk settings of the class-aware variants.
        network: Network shape and initialisation.
        sampling: Correspondence counts and tests.
        augmentation: Augmentation strengths.
        clutter: Synthetic clutter pairs and the background margin (off by default).
        loss: The match loss (the paper's L2 by default, or the distributional softmax).
    """

    iterations: int = 3500
    batch_size: int = 1
    lr: float = 1e-4
    lr_decay: float = 0.9
    lr_decay_every: int = 250
    weight_decay: float = 1e-4
    margin: float = 0.5
    height: int | None = None
    width: int | None = None
    augment: bool = True
    seed: int = 0
    device: str | None = None
    checkpoint_every: int = 250
    keep_checkpoints: int = 2
    log_every: int = 10
    image_log_every: int = 250
    max_cached_frames: int = 4096
    graph: Path | None = None
    init_from: Path | None = None
    class_aware: ClassAwareConfig = field(default_factory=ClassAwareConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    sampling: SamplingConfig = field(default_factory=SamplingConfig)
    augmentation: AugmentConfig = field(default_factory=AugmentConfig)
    clutter: ClutterConfig = field(default_factory=ClutterConfig)
    loss: LossConfig = field(default_factory=LossConfig)

    def __post_init__(self) -> None:
        """Raises :class:`OptionError` (a ValueError) naming the option out of range."""
        for name in ("iterations", "batch_size", "lr_decay_every", "checkpoint_every",
                     "log_every", "image_log_every", "keep_checkpoints", "max_cached_frames"):
            at_least(f"--{name.replace('_', '-')}", getattr(self, name), 1)
        for name in ("lr", "margin"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise OptionError(f"--{name}", f"must be a positive finite number, got {value}")
        if self.device is not None:
            import torch

            try:
                torch.device(self.device)
            except (RuntimeError, ValueError):
                raise OptionError("--device", f"{self.device!r} is not a torch device (cpu, "
                                              f"cuda, cuda:1, mps, ...)") from None
        if (self.height is None) != (self.width is None):
            given, missing = ("--height", "--width") if self.width is None else (
                "--width", "--height")
            raise OptionError(given, f"needs {missing} too (give both, or neither for the "
                                     f"dataset's own size)")
        for name in ("height", "width"):
            if getattr(self, name) is not None:
                at_least(f"--{name}", getattr(self, name), 8)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (paths as strings)."""
        return _jsonable(dataclasses.asdict(self))


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


DEFAULT_CONFIG = TrainConfig()


# what a resumed run must share with the run it continues: the variant, the data, the
# network's shape, the loss and what it samples (iterations, checkpointing, logging and the
# device may change). ``variant`` and ``dataset`` are not TrainConfig fields: the loop adds
# them to both records. A key ending in ``.*`` stands for every setting under it.
RESUME_KEYS = ("variant", "dataset", "network.backbone", "network.descriptor_dim",
               "batch_size", "margin", "seed", "height", "width", "lr", "lr_decay",
               "lr_decay_every", "weight_decay", "class_aware.soft_weight",
               "class_aware.soft_warmup", "class_aware.soft_normalise",
               "class_aware.separate_negatives", "augment", "augmentation.*", "sampling.*",
               "class_aware.*", "clutter.*", "loss.*", "network.norm", "network.decoder",
               "init_from")

# settings under a ``.*`` key that do not change what is trained
RESUME_IGNORED = ("class_aware.featuriser_weights",)


def resume_conflicts(saved: dict[str, Any], current: dict[str, Any]) -> list[str]:
    """``"key: saved -> current"`` for each :data:`RESUME_KEYS` setting that differs.

    Both are :meth:`TrainConfig.to_dict` forms (the loop adds ``variant`` and ``dataset``,
    the dataset's fingerprint); a key the saved run does not record (an older run) is not
    compared.
    """
    def get(d: dict[str, Any], dotted: str) -> tuple[bool, Any]:
        for part in dotted.split("."):
            if not isinstance(d, dict) or part not in d:
                return False, None
            d = d[part]
        return True, d

    def leaves(prefix: str, value: Any) -> list[str]:
        if not isinstance(value, dict):
            return [prefix]
        return [key for k, v in value.items() for key in leaves(f"{prefix}.{k}", v)]

    keys: list[str] = []
    for key in RESUME_KEYS:
        if key.endswith(".*"):
            found, subtree = get(current, key[:-2])
            keys += leaves(key[:-2], subtree) if found else []
        else:
            keys.append(key)
    out = []
    for key in dict.fromkeys(keys):
        (has_old, old), (_, new) = get(saved, key), get(current, key)
        if has_old and old != new and key not in RESUME_IGNORED:
            out.append(f"{key}: {old!r} -> {new!r}")
    return out
