"""The ``shape-colour`` featuriser: the object's 3D extent and its colours, no network.

What the robot records beside the RGB image (depth, intrinsics, the object mask) gives the
visible part of the object as a point cloud. Two view-robust summaries of one frame:

* **Extent**: the square roots of the eigenvalues of the point cloud's covariance, largest
  first, in centimetres, after a voxel down-sampling that makes the density uniform (near
  surfaces are not over-counted). A can and a book differ in these three numbers from every
  side; instances of one category differ in size.
* **Proportions** (``shape-proportion-colour`` only): the second and third extent over the
  first. They do not change with size, so two cans of different sizes (or an apple and an
  orange) agree in them where they differ in extent and colour.
* **Colour**: a hue x saturation histogram of the chromatic mask pixels plus a value
  histogram of the grey ones (saturation below ``min_saturation``), normalised to sum 1
  and square-rooted (so the Euclidean distance is the Hellinger distance between the
  histograms).

:meth:`ShapeColourFeaturiser.fit` standardises every dimension on the training sequences
and weights each block by ``1 / sqrt(its dimension)`` times the block's weight (extent 1.5,
colour 1, proportions 0 for ``shape-colour`` and 2 for ``shape-proportion-colour``), so the
3 extent numbers weigh 1.5 times as much as the whole colour histogram in a Euclidean
distance. Everything is deterministic;
nothing is learned but a mean and a scale per dimension.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from cadon_viz.data import Frame
from cadon_viz.graph.features import Featuriser, FeaturiserConfig, FeaturiserError


@dataclass(frozen=True)
class ShapeColourConfig:
    """Parameters of :class:`ShapeColourFeaturiser`.

    Attributes:
        voxel: Voxel side (metres) of the down-sampling before the extent.
        erode: Mask erosion in pixels before back-projection (drops mixed edge depths).
        hue_bins: Hue bins of the colour histogram.
        saturation_bins: Saturation bins of chromatic pixels.
        grey_bins: Value bins of grey pixels.
        min_saturation: Saturation (0..1) below which a pixel counts as grey.
        extent_weight: Weight of the extent block against the colour block.
        proportion_weight: Weight of the proportions block (0: no such block).
    """

    voxel: float = 0.004
    erode: int = 1
    hue_bins: int = 16
    saturation_bins: int = 2
    grey_bins: int = 4
    min_saturation: float = 0.2
    extent_weight: float = 1.5
    proportion_weight: float = 0.0

    def __post_init__(self) -> None:
        if self.extent_weight < 0 or self.proportion_weight < 0:
            raise ValueError("shape-colour block weights must be >= 0, got extent "
                             f"{self.extent_weight} and proportions {self.proportion_weight}")


def object_points(depth: np.ndarray, mask: np.ndarray, K: np.ndarray, erode: int = 1
                  ) -> np.ndarray:
    """Camera-frame 3D points ``(N, 3)`` of the mask pixels with a depth reading.

    Args:
        depth: ``(H, W)`` depth in metres, 0 for no reading.
        mask: ``(H, W)`` bool object mask.
        K: 3x3 intrinsics.
        erode: Pixels eroded from the mask first (0: none).
    """
    m = np.asarray(mask, dtype=bool)
    if erode > 0:
        kernel = np.ones((2 * erode + 1, 2 * erode + 1), np.uint8)
        m = cv2.erode(m.astype(np.uint8), kernel).astype(bool)
    m &= np.asarray(depth) > 0
    v, u = np.nonzero(m)
    z = np.asarray(depth, dtype=np.float64)[v, u]
    x = (u - K[0, 2]) * z / K[0, 0]
    y = (v - K[1, 2]) * z / K[1, 1]
    return np.stack([x, y, z], axis=1)


def voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """The mean point of every occupied voxel of side ``voxel`` (metres)."""
    if len(points) == 0 or voxel <= 0:
        return points
    keys = np.floor(points / voxel).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    sums = np.zeros((len(counts), 3))
    np.add.at(sums, inverse.ravel(), points)
    return sums / counts[:, None]


def extent(points: np.ndarray) -> np.ndarray:
    """Square roots of the covariance eigenvalues, largest first, in cm; zeros below 3 points."""
    if len(points) < 3:
        return np.zeros(3)
    eig = np.linalg.eigvalsh(np.cov((points - points.mean(0)).T))
    return 100.0 * np.sqrt(np.maximum(eig, 0.0))[::-1]


def proportions(extents: np.ndarray) -> np.ndarray:
    """The second and third extent over the first (largest); zeros for a zero extent."""
    e = np.asarray(extents, dtype=np.float64)
    if e[0] <= 0:
        return np.zeros(2)
    return e[1:3] / e[0]


def colour_histogram(rgb: np.ndarray, mask: np.ndarray, hue_bins: int = 16,
                     saturation_bins: int = 2, grey_bins: int = 4,
                     min_saturation: float = 0.2) -> np.ndarray:
    """Square-rooted, L1-normalised colour histogram of the mask pixels (module docstring).

    Returns:
        ``(hue_bins * saturation_bins + grey_bins,)``; zeros for an empty mask.
    """
    out = np.zeros(hue_bins * saturation_bins + grey_bins)
    m = np.asarray(mask, dtype=bool)
    if not m.any():
        return out
    hsv = cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), cv2.COLOR_RGB2HSV_FULL)
    h, s, v = (hsv[m].astype(np.float64) / 256.0).T
    chromatic = s >= min_saturation
    s_bin = ((s[chromatic] - min_saturation) / (1.0 - min_saturation) * saturation_bins)
    s_bin = np.minimum(s_bin.astype(np.int64), saturation_bins - 1)
    h_bin = (h[chromatic] * hue_bins).astype(np.int64) % hue_bins
    np.add.at(out, h_bin * saturation_bins + s_bin, 1.0)
    g_bin = np.minimum((v[~chromatic] * grey_bins).astype(np.int64), grey_bins - 1)
    np.add.at(out, hue_bins * saturation_bins + g_bin, 1.0)
    return np.sqrt(out / out.sum())


def frame_summary(rgb: np.ndarray, depth: np.ndarray, mask: np.ndarray, K: np.ndarray,
                  config: ShapeColourConfig = ShapeColourConfig()) -> np.ndarray:
    """Unscaled ``[extent (3), proportions (2, where weighted), colour histogram]`` of one
    frame."""
    points = voxel_downsample(object_points(depth, mask, K, config.erode), config.voxel)
    colour = colour_histogram(rgb, mask, config.hue_bins, config.saturation_bins,
                              config.grey_bins, config.min_saturation)
    size = extent(points)
    shape = [size, proportions(size)] if config.proportion_weight > 0 else [size]
    return np.concatenate([*shape, colour])


def block_weights(config: ShapeColourConfig) -> np.ndarray:
    """Each dimension's block weight over ``sqrt(the block's dimension)``: extent (3),
    proportions (2, where weighted), colour."""
    n_colour = config.hue_bins * config.saturation_bins + config.grey_bins
    blocks = [np.full(3, config.extent_weight / np.sqrt(3))]
    if config.proportion_weight > 0:
        blocks.append(np.full(2, config.proportion_weight / np.sqrt(2)))
    return np.concatenate([*blocks, np.full(n_colour, 1.0 / np.sqrt(n_colour))])


class ShapeColourFeaturiser(Featuriser):
    """Object extent from depth and colour histogram, standardised (module docstring).

    Args:
        config: Summary parameters.
    """

    name = "shape-colour"

    def __init__(self, config: ShapeColourConfig = ShapeColourConfig()):
        self.config = config
        self.dim = len(block_weights(config))
        self.mean: np.ndarray | None = None
        self.weight: np.ndarray | None = None  # per dimension: block weight / std
        self._fitted: dict[tuple[str, int], np.ndarray] = {}  # summaries read by fit

    def summaries(self, frames: Sequence[Frame]) -> np.ndarray:
        """``(B, dim)`` unscaled summaries (frames seen by :meth:`fit` are not read again)."""
        rows = [self._fitted.get((str(f.scene_dir), f.index))
                if (str(f.scene_dir), f.index) in self._fitted
                else frame_summary(f.rgb(), f.depth(), f.mask(), f.K, self.config)
                for f in frames]
        return np.array(rows, dtype=np.float64).reshape(len(rows), self.dim)

    def fit(self, sequences: Sequence[Sequence[Frame]]) -> None:
        """Per-dimension mean and scale over every frame of the training sequences."""
        frames = [f for s in sequences for f in s]
        if not frames:
            raise FeaturiserError("shape-colour needs at least one frame to fit")
        self._fitted = {}
        x = self.summaries(frames)
        self._fitted = {(str(f.scene_dir), f.index): row
                        for f, row in zip(frames, x, strict=True)}
        std = x.std(0)
        std[std < 1e-9] = 1.0
        self.mean, self.weight = x.mean(0), block_weights(self.config) / std

    def featurise_frames(self, frames: Sequence[Frame]) -> np.ndarray:
        if self.mean is None or self.weight is None:
            raise FeaturiserError("shape-colour featuriser used before fit(sequences)")
        return ((self.summaries(frames) - self.mean) * self.weight).astype(np.float32)

    def __call__(self, rgbs, masks) -> np.ndarray:
        raise FeaturiserError("shape-colour needs depth and intrinsics: call "
                              "featurise_frames(frames) with dataset frames")


def make_shape_colour(config: FeaturiserConfig) -> Featuriser:
    """Factory (takes no weights; the options of ``config`` do not apply)."""
    return ShapeColourFeaturiser()


class ShapeProportionColourFeaturiser(ShapeColourFeaturiser):
    """``shape-colour`` plus the extent's proportions, weighted 2 (module docstring)."""

    name = "shape-proportion-colour"

    def __init__(self, config: ShapeColourConfig = ShapeColourConfig(proportion_weight=2.0)):
        if config.proportion_weight <= 0:
            raise FeaturiserError("shape-proportion-colour needs a positive proportion weight")
        super().__init__(config)


def make_shape_proportion_colour(config: FeaturiserConfig) -> Featuriser:
    """Factory (takes no weights; the options of ``config`` do not apply)."""
    return ShapeProportionColourFeaturiser()
