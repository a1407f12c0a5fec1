"""Frames as training tensors at the training resolution, cached in memory, and
the sampler of frame pairs with enough camera motion.

Colour is resized with area averaging; depth and masks by nearest pixel centre,
so they stay exact; the intrinsics are scaled to match (pixel centres stay at
integer coordinates: ``u' = (u + 0.5) * s - 0.5``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from cadon_viz.data import DatasetError, Frame, Scene
from cadon_viz.model.correspondences import valid_pair_matrix
from cadon_viz.model.scale import resize_image


@dataclass(frozen=True)
class FrameTensors:
    """A batch of frames. ``rgb`` uint8 ``(n, 3, H, W)``; ``depth`` float ``(n, H, W)``
    metres; ``mask`` bool ``(n, H, W)``; ``K`` ``(n, 3, 3)``; ``T_world_camera`` ``(n, 4, 4)``."""

    rgb: torch.Tensor
    depth: torch.Tensor
    mask: torch.Tensor
    K: torch.Tensor
    T_world_camera: torch.Tensor

    def to(self, device: torch.device) -> FrameTensors:
        return FrameTensors(*(t.to(device, non_blocking=True) for t in vars(self).values()))


def scaled_intrinsics(K: np.ndarray, sx: float, sy: float) -> np.ndarray:
    """Intrinsics of an image resized by ``sx`` horizontally and ``sy`` vertically."""
    K = np.asarray(K, dtype=np.float64).copy()
    K[0, 0] *= sx
    K[0, 1] *= sx
    K[1, 1] *= sy
    K[0, 2] = (K[0, 2] + 0.5) * sx - 0.5
    K[1, 2] = (K[1, 2] + 0.5) * sy - 0.5
    return K


def _nearest(image: np.ndarray, height: int, width: int) -> np.ndarray:
    rows = np.minimum(((np.arange(height) + 0.5) * image.shape[0] / height).astype(int),
                      image.shape[0] - 1)
    cols = np.minimum(((np.arange(width) + 0.5) * image.shape[1] / width).astype(int),
                      image.shape[1] - 1)
    return image[rows[:, None], cols[None, :]]


def load_frame(frame: Frame, height: int | None, width: int | None,
               instances: bool = False) -> FrameTensors:
    """One frame as tensors (batch of one) at ``height x width`` (native when None).

    ``instances`` takes the mask as ``instance mask > 0`` (every object of a multi-object
    frame; the object mask where a frame has no instance mask) instead of the object mask.
    """
    rgb, depth = frame.rgb(), frame.depth()
    mask = frame.instance_mask() > 0 if instances else frame.mask()
    h, w = height or frame.height, width or frame.width
    K = np.asarray(frame.K, np.float64)
    if (h, w) != (frame.height, frame.width):
        rgb = resize_image(rgb, h, w)  # as AtTrainingSize resizes at inference
        depth, mask = _nearest(depth, h, w), _nearest(mask, h, w)
        K = scaled_intrinsics(K, w / frame.width, h / frame.height)
    return FrameTensors(
        rgb=torch.from_numpy(np.array(rgb, dtype=np.uint8)).permute(2, 0, 1)[None].contiguous(),
        depth=torch.from_numpy(np.array(depth, dtype=np.float32))[None],
        mask=torch.from_numpy(np.array(mask, dtype=bool))[None],
        K=torch.from_numpy(K.astype(np.float32))[None],
        T_world_camera=torch.from_numpy(np.asarray(frame.T_world_camera, np.float32))[None],
    )


class FrameStore:
    """Loads frames at the training resolution and keeps them in (CPU) memory.

    Args:
        scenes: The scenes frames are addressed in, by position.
        height: Training image height (None: native).
        width: Training image width (None: native).
        max_cached: Most frames kept; beyond that the oldest are dropped.
        instances: Masks from the instance masks (``instance > 0``, see :func:`load_frame`).
    """

    def __init__(self, scenes: list[Scene], height: int | None, width: int | None,
                 max_cached: int = 4096, instances: bool = False):
        self.scenes = scenes
        self.instances = instances
        self.height, self.width = height, width
        self.max_cached = max_cached
        self._cache: dict[tuple[int, int], FrameTensors] = {}

    def get(self, scene: int, position: int) -> FrameTensors:
        key = (scene, position)
        if key not in self._cache:
            if len(self._cache) >= self.max_cached:
                self._cache.pop(next(iter(self._cache)))
            frame = self.scenes[scene].frames[position]
            self._cache[key] = load_frame(frame, self.height, self.width, self.instances)
        return self._cache[key]

    def batch(self, keys: list[tuple[int, int]], device: torch.device) -> FrameTensors:
        """Frames ``(scene, position)`` stacked into one batch on ``device``."""
        parts = [self.get(*k) for k in keys]
        stacked = FrameTensors(
            *(torch.cat([getattr(p, name) for p in parts]) for name in vars(parts[0]))
        )
        return stacked.to(device)


class PairSampler:
    """Draws ``(scene, frame_a, frame_b)`` positions whose cameras moved enough.

    Args:
        scenes: Candidate scenes.
        min_translation: Metres of camera translation that make a pair valid ...
        min_rotation_deg: ... or degrees of camera rotation.
        root: Dataset folder, named in errors.
    """

    def __init__(self, scenes: list[Scene], min_translation: float, min_rotation_deg: float,
                 root: str = "dataset"):
        self.partners: list[list[np.ndarray]] = []
        self.usable: list[int] = []
        self.with_partner: list[np.ndarray] = []
        for i, scene in enumerate(scenes):
            poses = np.stack([f.T_world_camera for f in scene.frames]) if scene.frames else None
            if poses is None or len(poses) < 2:
                self.partners.append([])
                self.with_partner.append(np.zeros(0, dtype=int))
                continue
            ok = valid_pair_matrix(poses, min_translation, min_rotation_deg)
            self.partners.append([np.flatnonzero(row) for row in ok])
            self.with_partner.append(np.flatnonzero(ok.any(axis=1)))
            if ok.any():
                self.usable.append(i)
        if not self.usable:
            raise DatasetError(
                root,
                f"no pair of frames in any scene has the camera moved at least "
                f"{min_translation} m or {min_rotation_deg} degrees; nothing to train on",
            )

    def sample(self, rng: np.random.Generator) -> tuple[int, int, int]:
        scene = int(self.usable[rng.integers(len(self.usable))])
        with_partner = self.with_partner[scene]
        a = int(with_partner[rng.integers(len(with_partner))])
        partners = self.partners[scene][a]
        return scene, a, int(partners[rng.integers(len(partners))])
