"""The Dense Object Nets network: a dilated ResNet (output stride 8), a 1x1 conv
to ``D`` descriptor dimensions and bilinear upsampling back to the input size.

Two alternatives for training from random weights at batch 1 (``NetworkConfig``):
``norm="group"`` replaces every BatchNorm by a GroupNorm (statistics per image, not per
batch), and ``decoder="fpn"`` keeps the ResNet's strides (its last stages at 1/16 and 1/32,
a fraction of the dilated network's FLOPs) and brings them back to 1/8 through a small
feature pyramid: 1x1 laterals of stages 2-4, top-down upsampling and sums, one 3x3 conv.

Images go in as ``float (B, 3, H, W)`` RGB in ``[0, 1]``; the ImageNet mean/std
normalisation happens inside the model so every caller feeds the same thing.

ImageNet weights are used when they are already on disk (the torch hub cache,
or a file named by ``weights_path``); nothing is ever downloaded. Without them
the backbone starts from random weights and one log line says so.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import torch
import torch.nn.functional as F
from torch import nn

log = logging.getLogger(__name__)

Backbone = Literal["resnet18", "resnet34", "resnet50"]
Norm = Literal["batch", "group"]
Decoder = Literal["dilated", "fpn"]
FPN_CHANNELS = 128

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)

# torchvision's ImageNet weight files, as named in the torch hub cache.
_HUB_FILES: dict[str, tuple[str, ...]] = {
    "resnet18": ("resnet18-f37072fd.pth",),
    "resnet34": ("resnet34-b627a593.pth",),
    "resnet50": ("resnet50-11ad3fa6.pth", "resnet50-0676ba61.pth"),
}


@dataclass(frozen=True)
class NetworkConfig:
    """Shape of a descriptor network.

    Attributes:
        backbone: ResNet depth of the encoder.
        descriptor_dim: Descriptor dimensions ``D`` (the paper uses 3 and 5).
        imagenet: Start from ImageNet weights when they are present on disk.
        weights_path: ImageNet state dict to load (``.pth`` or ``.safetensors``)
            instead of looking in the torch hub cache; must exist when given.
        norm: ``batch`` (BatchNorm, the paper's) or ``group`` (GroupNorm, 32 groups).
        decoder: ``dilated`` (the paper's dilated stages 3-4) or ``fpn`` (a feature
            pyramid over the plain ResNet, output stride 8 as well).
    """

    backbone: Backbone = "resnet34"
    descriptor_dim: int = 5
    imagenet: bool = True
    weights_path: Path | None = None
    norm: Norm = "batch"
    decoder: Decoder = "dilated"


def _dilate_layer(layer: nn.Sequential, dilation: int, first_dilation: int) -> None:
    """Turns a strided ResNet stage into a dilated one with stride 1, in place.

    The first block keeps the previous stage's dilation (as torchvision's own
    ``replace_stride_with_dilation`` does); the remaining blocks use ``dilation``.
    Padding equals the dilation, so spatial sizes are kept.
    """
    for i, block in enumerate(layer):
        d = first_dilation if i == 0 else dilation
        for module in block.modules():
            if isinstance(module, nn.Conv2d):
                module.stride = (1, 1)
                if module.kernel_size == (3, 3):
                    module.dilation = (d, d)
                    module.padding = (d, d)


def group_norm(channels: int) -> nn.GroupNorm:
    """GroupNorm with 32 groups (fewer where ``channels`` is not a multiple of 32)."""
    groups = 32
    while channels % groups:
        groups //= 2
    return nn.GroupNorm(groups, channels)


def _backbone_module(name: Backbone, norm: Norm = "batch") -> nn.Module:
    from torchvision import models

    builders = {"resnet18": models.resnet18, "resnet34": models.resnet34,
                "resnet50": models.resnet50}
    if name not in builders:
        raise ValueError(f"unknown backbone {name!r}; choose one of {sorted(builders)}")
    if norm not in ("batch", "group"):
        raise ValueError(f"unknown norm {norm!r}; choose batch or group")
    return builders[name](weights=None, norm_layer=group_norm if norm == "group" else None)


class PyramidDecoder(nn.Module):
    """Stride-8 features from ResNet stages 2-4 (strides 8, 16, 32): 1x1 laterals to
    ``channels``, top-down nearest upsampling and sums, then a 3x3 conv and ReLU.

    Args:
        in_channels: Channels of stages 2, 3 and 4.
        channels: Channels of the pyramid.
    """

    def __init__(self, in_channels: tuple[int, int, int], channels: int = FPN_CHANNELS):
        super().__init__()
        self.laterals = nn.ModuleList(nn.Conv2d(c, channels, 1) for c in in_channels)
        self.smooth = nn.Conv2d(channels, channels, 3, padding=1)

    def forward(self, c2: torch.Tensor, c3: torch.Tensor, c4: torch.Tensor) -> torch.Tensor:
        top = self.laterals[2](c4)
        top = self.laterals[1](c3) + F.interpolate(top, size=c3.shape[-2:], mode="nearest")
        top = self.laterals[0](c2) + F.interpolate(top, size=c2.shape[-2:], mode="nearest")
        return F.relu(self.smooth(top))


def _stage_channels(layer: nn.Sequential) -> int:
    last = layer[-1]
    return (last.conv3 if hasattr(last, "conv3") else last.conv2).out_channels


def _read_state_dict(path: Path) -> dict[str, torch.Tensor]:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: ImageNet weights file is missing")
    try:
        if path.suffix == ".safetensors":
            from safetensors.torch import load_file

            return load_file(str(path))
        # weights_only refuses anything but tensors and plain containers.
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - any reader failure is a bad file
        raise ValueError(f"{path}: not a readable state dict ({e})") from None
    if not isinstance(state, dict):
        raise ValueError(f"{path}: expected a state dict, found {type(state).__name__}")
    return state


def find_imagenet_weights(backbone: Backbone) -> Path | None:
    """The ImageNet weight file of ``backbone`` in the torch hub cache, if present."""
    folder = Path(torch.hub.get_dir()) / "checkpoints"
    for name in _HUB_FILES.get(backbone, ()):
        if (folder / name).is_file():
            return folder / name
    return None


class DenseObjectNet(nn.Module):
    """Dilated ResNet encoder + 1x1 descriptor head, upsampled to the input size.

    Args:
        config: Backbone, descriptor size and initialisation.
    """

    def __init__(self, config: NetworkConfig = NetworkConfig()):
        super().__init__()
        if config.descriptor_dim < 1:
            raise ValueError(f"descriptor_dim must be >= 1, got {config.descriptor_dim}")
        self.config = config
        if config.decoder not in ("dilated", "fpn"):
            raise ValueError(f"unknown decoder {config.decoder!r}; choose dilated or fpn")
        resnet = _backbone_module(config.backbone, config.norm)
        self.init_source = self._initialise(resnet, config)
        self.stem = nn.Sequential(resnet.conv1, resnet.bn1, resnet.relu, resnet.maxpool)
        self.layer1, self.layer2 = resnet.layer1, resnet.layer2
        self.layer3, self.layer4 = resnet.layer3, resnet.layer4
        self.decoder: PyramidDecoder | None = None
        if config.decoder == "fpn":
            self.decoder = PyramidDecoder(tuple(_stage_channels(layer) for layer in (
                resnet.layer2, resnet.layer3, resnet.layer4)))
            channels = FPN_CHANNELS
        else:
            _dilate_layer(resnet.layer3, dilation=2, first_dilation=1)
            _dilate_layer(resnet.layer4, dilation=4, first_dilation=2)
            channels = resnet.fc.in_features
        self.head = nn.Conv2d(channels, config.descriptor_dim, kernel_size=1)
        self.register_buffer(
            "mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False
        )
        self.register_buffer(
            "std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False
        )

    @staticmethod
    def _initialise(resnet: nn.Module, config: NetworkConfig) -> str:
        """Loads ImageNet weights when available; returns where the weights came from."""
        path = config.weights_path
        if path is None and config.imagenet:
            path = find_imagenet_weights(config.backbone)
        if path is None:
            if config.imagenet:  # asked for but absent: say so once, loudly
                log.warning(
                    "%s: ImageNet weights are not in the torch hub cache (%s); starting from "
                    "random initialisation (nothing is downloaded)", config.backbone,
                    Path(torch.hub.get_dir()) / "checkpoints",
                )
            else:
                log.info("%s: random initialisation (ImageNet disabled)", config.backbone)
            return "random"
        state = _read_state_dict(Path(path))
        state = {k: v for k, v in state.items() if not k.startswith("fc.")}
        if config.norm == "group":  # GroupNorm keeps the affine weights, not running stats
            stats = ("running_mean", "running_var", "num_batches_tracked")
            state = {k: v for k, v in state.items() if not k.endswith(stats)}
        missing, unexpected = resnet.load_state_dict(state, strict=False)
        missing = [k for k in missing if not k.startswith("fc.")]
        if missing or unexpected:
            raise ValueError(
                f"{path}: not {config.backbone} weights (missing {missing[:3]}, "
                f"unexpected {unexpected[:3]})"
            )
        log.info("%s: ImageNet weights from %s", config.backbone, path)
        return str(path)

    @property
    def descriptor_dim(self) -> int:
        return self.config.descriptor_dim

    def features(self, images: torch.Tensor) -> torch.Tensor:
        """Stride-8 descriptor map ``(B, D, ceil(H/8), ceil(W/8))`` before upsampling."""
        x = (images - self.mean.to(images.dtype)) / self.std.to(images.dtype)
        x = self.stem(x)
        c2 = self.layer2(self.layer1(x))
        c3 = self.layer3(c2)
        c4 = self.layer4(c3)
        if self.decoder is not None:
            return self.head(self.decoder(c2, c3, c4))
        return self.head(c4)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """Dense descriptors.

        Args:
            images: ``float (B, 3, H, W)`` RGB in ``[0, 1]``.

        Returns:
            ``(B, D, H, W)`` descriptors, one per input pixel.
        """
        if images.ndim != 4 or images.shape[1] != 3:
            raise ValueError(f"images must be (B, 3, H, W), got {tuple(images.shape)}")
        coarse = self.features(images)
        return F.interpolate(coarse, size=images.shape[-2:], mode="bilinear", align_corners=False)
