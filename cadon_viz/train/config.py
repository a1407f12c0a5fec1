"""The training configuration: one frozen dataclass, read from the command line by tyro.

Defaults follow the paper: 3,500 iterations, Adam at lr 1e-4 decayed by 0.9
every 250 steps, weight decay 1e-4, D = 5, margin M = 0.5.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cadon_viz.errors import OptionError, at_least
from cadon_viz.model.augment import AugmentConfig
from cadon_viz.model.correspondences import SamplingConfig
from cadon_viz.model.network import NetworkConfig
from cadon_viz.train.graph_setup import ClassAwareConfig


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
        class_aware: Featuriser, K and walk settings of the class-aware variants.
        network: Network shape and initialisation.
        sampling: Correspondence counts and tests.
        augmentation: Augmentation strengths.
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
    class_aware: ClassAwareConfig = field(default_factory=ClassAwareConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    sampling: SamplingConfig = field(default_factory=SamplingConfig)
    augmentation: AugmentConfig = field(default_factory=AugmentConfig)

    def __post_init__(self) -> None:
        """Raises :class:`OptionError` (a ValueError) naming the option out of range."""
        for name in ("iterations", "batch_size", "lr_decay_every", "checkpoint_every",
                     "log_every", "image_log_every"):
            at_least(f"--{name.replace('_', '-')}", getattr(self, name), 1)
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


# what a resumed run must share with the run it continues: the loss and what it samples
# (iterations, checkpointing, logging and the device may change)
RESUME_KEYS = ("batch_size", "margin", "seed", "height", "width", "lr", "lr_decay",
               "lr_decay_every", "weight_decay", "class_aware.soft_weight",
               "class_aware.soft_warmup", "class_aware.soft_normalise",
               "class_aware.separate_negatives")


def resume_conflicts(saved: dict[str, Any], current: dict[str, Any]) -> list[str]:
    """``"key: saved -> current"`` for each :data:`RESUME_KEYS` setting that differs.

    Both are :meth:`TrainConfig.to_dict` forms; a key the saved run does not record (an
    older run) is not compared.
    """
    def get(d: dict[str, Any], dotted: str) -> tuple[bool, Any]:
        for part in dotted.split("."):
            if not isinstance(d, dict) or part not in d:
                return False, None
            d = d[part]
        return True, d

    out = []
    for key in RESUME_KEYS:
        (has_old, old), (_, new) = get(saved, key), get(current, key)
        if has_old and old != new:
            out.append(f"{key}: {old!r} -> {new!r}")
    return out
