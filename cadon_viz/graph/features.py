"""Frame featurisers for the similarity graph, and a registry to add more.

A featuriser maps RGB frames and their object masks to one float32 vector per frame. The
built-in ones need no trained DON:

* ``raw``: the masked object crop resized to 32 x 32, flattened (3,072-d, values in [0, 1]).
* ``resnet50-random``: a frozen, randomly initialised (seeded) torchvision ResNet-50,
  global-average-pooled (2,048-d), on a 224 x 224 masked crop.
* ``resnet50-imagenet``: the same with torchvision's ImageNet weights, loaded from a given
  file or found in the torch hub cache; never downloaded.

Adding one (e.g. ``masked-descriptor`` or a contrastive CNN): subclass :class:`Featuriser`,
write a factory ``make(config: FeaturiserConfig) -> Featuriser`` and either add one line
``"name": "module:make"`` to :data:`FEATURISERS` (a :class:`cadon_viz.registry.LazyRegistry`)
or call :func:`register_featuriser`.
A featuriser that must learn from the training sequences first (the contrastive CNN)
overrides :meth:`Featuriser.fit`, which :func:`featurise_sequences` calls before featurising.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from cadon_viz.data import Frame, Scene
from cadon_viz.data.scene import evenly_spaced
from cadon_viz.registry import LazyRegistry

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


class FeaturiserError(Exception):
    """A featuriser that cannot be built (unknown name, missing weights)."""


@dataclass(frozen=True)
class FeaturiserConfig:
    """Options every factory receives; each featuriser uses the ones it needs.

    Attributes:
        seed: Seed of random weights.
        weights: A weights file: a torchvision ImageNet state dict for ``resnet50-imagenet``,
            a DON checkpoint for descriptor featurisers.
        crop_size: Side of the square object crop (``None``: the featuriser's default).
        batch_size: Frames per forward pass.
        device: Torch device.
    """

    seed: int = 0
    weights: Path | None = None
    crop_size: int | None = None
    batch_size: int = 32
    device: str = "cpu"


def crop_box(mask: np.ndarray, pad: float = 0.1) -> tuple[int, int, int]:
    """Square window ``(top, left, side)`` around the mask's bounding box, padded by ``pad``.

    An empty mask gives the square around the whole image.
    """
    h, w = mask.shape
    ys, xs = np.nonzero(mask)
    if len(ys) == 0:
        y0, y1, x0, x1 = 0, h, 0, w
    else:
        y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
    side = max(1, int(np.ceil(max(y1 - y0, x1 - x0) * (1 + pad))))
    cy, cx = (y0 + y1) / 2, (x0 + x1) / 2
    return int(np.floor(cy - side / 2)), int(np.floor(cx - side / 2)), side


def crop_object(rgb: np.ndarray, mask: np.ndarray, pad: float = 0.1) -> np.ndarray:
    """The masked object in a square crop, zero outside the mask and the image.

    Args:
        rgb: ``(H, W, 3)`` uint8.
        mask: ``(H, W)`` bool; an empty mask keeps the whole (unmasked) image.
        pad: Relative margin around the bounding box.

    Returns:
        ``(side, side, 3)`` float32 in [0, 1].
    """
    mask = np.asarray(mask, dtype=bool)
    image = rgb.astype(np.float32) / 255.0
    if mask.any():
        image = image * mask[..., None]
    top, left, side = crop_box(mask, pad)
    out = np.zeros((side, side, 3), dtype=np.float32)
    h, w = mask.shape
    y0, x0 = max(top, 0), max(left, 0)
    y1, x1 = min(top + side, h), min(left + side, w)
    out[y0 - top : y1 - top, x0 - left : x1 - left] = image[y0:y1, x0:x1]
    return out


def crops_tensor(
    rgbs: Sequence[np.ndarray], masks: Sequence[np.ndarray], size: int
) -> torch.Tensor:
    """``(B, 3, size, size)`` float32 masked object crops (antialiased bilinear resize)."""
    out = []
    for rgb, mask in zip(rgbs, masks, strict=True):
        crop = torch.from_numpy(crop_object(rgb, mask)).permute(2, 0, 1)[None]
        out.append(
            torch.nn.functional.interpolate(
                crop, size=(size, size), mode="bilinear", antialias=True, align_corners=False
            )
        )
    return torch.cat(out) if out else torch.zeros((0, 3, size, size))


class Featuriser:
    """Base class: frames in, ``(B, F)`` float32 features out.

    Attributes:
        name: Registry name.
        dim: Feature dimension.
    """

    name: str = ""
    dim: int = 0

    def fit(self, sequences: Sequence[Sequence[Frame]]) -> None:  # noqa: B027
        """Optional training on the training sequences before featurising (default: none)."""

    def __call__(self, rgbs: Sequence[np.ndarray], masks: Sequence[np.ndarray]) -> np.ndarray:
        raise NotImplementedError

    def featurise_frames(self, frames: Sequence[Frame]) -> np.ndarray:
        """Features of whole frames; the default reads RGB and mask and calls ``self``.

        Featurisers that need more of what the robot records (depth, intrinsics, pose)
        override this.
        """
        return self([f.rgb() for f in frames], [f.mask() for f in frames])


class RawFeaturiser(Featuriser):
    """Downscaled masked pixels (see the module docstring)."""

    name = "raw"

    def __init__(self, size: int = 32):
        self.size = size
        self.dim = 3 * size * size

    def __call__(self, rgbs, masks) -> np.ndarray:
        return crops_tensor(rgbs, masks, self.size).reshape(len(rgbs), -1).numpy()


class ResNetFeaturiser(Featuriser):
    """A frozen torchvision ResNet-50 without its classifier (global-pooled 2,048-d)."""

    dim = 2048

    def __init__(self, name: str, state_dict: dict | None, config: FeaturiserConfig):
        import torchvision

        self.name = name
        self.size = config.crop_size or 224
        self.batch_size = config.batch_size
        self.device = torch.device(config.device)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(config.seed)
            net = torchvision.models.resnet50(weights=None)
        if state_dict is not None:
            net.load_state_dict(state_dict)
        net.fc = torch.nn.Identity()
        self.net = net.eval().requires_grad_(False).to(self.device)
        self.mean = torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1)
        self.std = torch.tensor(IMAGENET_STD).view(1, 3, 1, 1)

    def __call__(self, rgbs, masks) -> np.ndarray:
        out = []
        for s in range(0, len(rgbs), self.batch_size):
            end = s + self.batch_size
            x = crops_tensor(rgbs[s:end], masks[s:end], self.size)
            x = ((x - self.mean) / self.std).to(self.device)
            with torch.inference_mode():
                out.append(self.net(x).float().cpu())
        return torch.cat(out).numpy() if out else np.zeros((0, self.dim), np.float32)


def _make_raw(config: FeaturiserConfig) -> Featuriser:
    return RawFeaturiser(config.crop_size or 32)


def _make_resnet_random(config: FeaturiserConfig) -> Featuriser:
    return ResNetFeaturiser("resnet50-random", None, config)


def imagenet_weight_candidates() -> list[Path]:
    """Where torchvision would have cached its ResNet-50 ImageNet weights."""
    import torchvision

    hub = Path(torch.hub.get_dir()) / "checkpoints"
    weights = torchvision.models.ResNet50_Weights
    return [hub / Path(w.url).name for w in (weights.IMAGENET1K_V2, weights.IMAGENET1K_V1)]


def _make_resnet_imagenet(config: FeaturiserConfig) -> Featuriser:
    if config.weights is not None:
        path = Path(config.weights)
        if not path.is_file():
            raise FeaturiserError(f"{path}: ImageNet weights file does not exist")
    else:
        found = [p for p in imagenet_weight_candidates() if p.is_file()]
        if not found:
            where = ", ".join(str(p) for p in imagenet_weight_candidates())
            raise FeaturiserError(
                "resnet50-imagenet needs torchvision's ResNet-50 ImageNet weights, which are "
                f"never downloaded: put them at one of {where} or pass --weights FILE "
                "(or use --featuriser resnet50-random)"
            )
        path = found[0]
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises many types for a bad file
        raise FeaturiserError(f"{path}: cannot read weights ({e})") from None
    if isinstance(state, dict) and "state_dict" in state:
        state = state["state_dict"]
    try:
        return ResNetFeaturiser("resnet50-imagenet", state, config)
    except (RuntimeError, TypeError) as e:
        raise FeaturiserError(f"{path}: not ResNet-50 weights ({e})") from None


Factory = Callable[[FeaturiserConfig], Featuriser]

FEATURISERS: LazyRegistry[Factory] = LazyRegistry("featuriser", {
    "raw": _make_raw,
    "resnet50-random": _make_resnet_random,
    "resnet50-imagenet": _make_resnet_imagenet,
    "masked-descriptor": "cadon_viz.graph.learned_features:make_masked_descriptor",
    "contrastive": "cadon_viz.graph.learned_features:make_contrastive",
    "shape-colour": "cadon_viz.graph.shape_features:make_shape_colour",
    "shape-proportion-colour": "cadon_viz.graph.shape_features:make_shape_proportion_colour",
}, allow_replace=True)
"""name -> factory, or ``"module:function"`` resolved on first use (keeps imports lazy)."""


def register_featuriser(name: str, factory: str | Factory) -> None:
    """Adds (or replaces) a featuriser factory under ``name``."""
    FEATURISERS.add(name, factory)


def available_featurisers() -> list[str]:
    return sorted(FEATURISERS)


def make_featuriser(name: str, config: FeaturiserConfig | None = None) -> Featuriser:
    """Builds the featuriser called ``name``.

    Raises:
        FeaturiserError: for an unknown name or a featuriser that cannot be built.
    """
    if name not in FEATURISERS:
        raise FeaturiserError(
            f"unknown featuriser {name!r}; available: {', '.join(available_featurisers())}"
        )
    return FEATURISERS.get(name)(config or FeaturiserConfig())


@dataclass(frozen=True, eq=False)
class SequenceFeatures:
    """Per-frame features of the training sequences.

    Attributes:
        features: ``(N, F)`` float32.
        sequence: ``(N,)`` int64 node (index into ``names``) of every frame.
        frame_index: ``(N,)`` int64 frame index within its scene.
        names: Scene name per node.
        labels: Category per node (``None`` entries when unknown).
        objects: Object instance per node.
    """

    features: np.ndarray
    sequence: np.ndarray
    frame_index: np.ndarray
    names: tuple[str, ...]
    labels: tuple[str | None, ...]
    objects: tuple[str | None, ...]


def training_sequences(scenes: Sequence[Scene], include_test: bool = False) -> list[Scene]:
    """The single-object scenes of the training split with at least one frame (one graph
    node each); ``include_test`` adds the test split's sequences too (for the app)."""
    return [s for s in scenes if s.meta.kind == "single_object" and len(s) > 0
            and (include_test or s.meta.split != "test")]


def featurise_sequences(
    scenes: Sequence[Scene],
    featuriser: Featuriser,
    batch_size: int = 32,
    max_frames: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> SequenceFeatures:
    """Featurises every frame (or ``max_frames`` evenly spread ones) of each sequence.

    Args:
        scenes: Training sequences (one node each, in this order).
        featuriser: A built featuriser; its :meth:`Featuriser.fit` is called first.
        batch_size: Frames read and featurised together.
        max_frames: At most this many frames per sequence.
        progress: Called with the number of frames just featurised.

    Raises:
        DatasetError: for an unreadable frame; ValueError: for no scenes.
    """
    if not scenes:
        raise ValueError("no training sequences (single_object scenes)")
    per_scene = [evenly_spaced(s.frames, max_frames) for s in scenes]
    featuriser.fit(per_scene)
    todo = [(i, f) for i, frames in enumerate(per_scene) for f in frames]
    chunks = []
    for s in range(0, len(todo), batch_size):
        batch = todo[s : s + batch_size]
        chunks.append(featuriser.featurise_frames([f for _, f in batch]))
        if progress is not None:
            progress(len(batch))
    first = [s.meta.objects[0] if s.meta.objects else None for s in scenes]
    return SequenceFeatures(
        features=np.concatenate(chunks).astype(np.float32, copy=False),
        sequence=np.array([i for i, _ in todo], dtype=np.int64),
        frame_index=np.array([f.index for _, f in todo], dtype=np.int64),
        names=tuple(s.name for s in scenes),
        labels=tuple(o.category if o else None for o in first),
        objects=tuple(o.object if o else None for o in first),
    )
