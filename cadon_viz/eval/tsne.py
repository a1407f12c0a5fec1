"""TSNE of dense descriptors sampled on objects, coloured by category and instance."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cadon_viz.data.scene import Dataset


@dataclass(frozen=True)
class PixelSample:
    """Descriptors of on-object pixels with the labels of their objects.

    Attributes:
        descriptors: ``(N, D)`` float32.
        categories: ``(N,)`` category name per pixel.
        instances: ``(N,)`` instance class name per pixel.
    """

    descriptors: np.ndarray
    categories: np.ndarray
    instances: np.ndarray


def sample_pixels(dataset: Dataset, describer, n_images: int = 50, n_pixels: int = 400,
                  seed: int = 0) -> PixelSample:
    """Descriptors at ``n_pixels`` random mask pixels of ``n_images`` single-object frames."""
    rng = np.random.default_rng(seed)
    pool = [(s, f) for s in dataset.by_kind("single_object") if s.meta.objects for f in s.frames]
    if not pool:
        raise ValueError(f"{dataset.root}: no labelled single-object frames to sample")
    picks = rng.choice(len(pool), size=min(n_images, len(pool)), replace=False)
    descs, cats, insts = [], [], []
    for i in sorted(picks):
        scene, frame = pool[i]
        mask = np.asarray(frame.mask())
        rows, cols = np.nonzero(mask)
        if rows.size == 0:
            continue
        take = rng.choice(rows.size, size=min(n_pixels, rows.size), replace=False)
        d = describer.describe(np.array(frame.rgb())[None])[0].float().cpu().numpy()
        descs.append(d[:, rows[take], cols[take]].T)
        obj = scene.meta.objects[0]
        cats += [obj.category] * take.size
        insts += [obj.object] * take.size
    return PixelSample(np.concatenate(descs).astype(np.float32), np.array(cats), np.array(insts))


def embed(descriptors: np.ndarray, seed: int = 0, perplexity: float = 30.0) -> np.ndarray:
    """``(N, 2)`` TSNE embedding (PCA initialised, seeded)."""
    from sklearn.manifold import TSNE

    perplexity = min(perplexity, max(2.0, (len(descriptors) - 1) / 3))
    return TSNE(n_components=2, perplexity=perplexity, init="pca", random_state=seed,
                learning_rate="auto").fit_transform(descriptors.astype(np.float64))


def _scatter(ax, xy: np.ndarray, labels: np.ndarray, title: str) -> None:
    names = sorted(set(labels.tolist()))
    cmap = __import__("matplotlib").colormaps["tab10" if len(names) <= 10 else "tab20"]
    for i, name in enumerate(names):
        sel = labels == name
        ax.scatter(xy[sel, 0], xy[sel, 1], s=2, color=cmap(i % cmap.N), label=name, alpha=0.7)
    ax.set_title(title, fontsize=10)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.legend(markerscale=4, fontsize=6, loc="best")


def plot_tsne(panels: Sequence[tuple[str, np.ndarray, PixelSample]], out: Path) -> Path:
    """One column per model: TSNE coloured by category (top) and instance (bottom)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(panels), figsize=(4.2 * len(panels), 8), squeeze=False)
    for col, (name, xy, sample) in enumerate(panels):
        _scatter(axes[0, col], xy, sample.categories, f"{name}: by category")
        _scatter(axes[1, col], xy, sample.instances, f"{name}: by instance")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
