"""A figure of synthetic clutter training pairs: A and B with their pasted objects, the
kept matches (green), the pasted non-matches (red: weight 1, dark: weight 0).

    .venv/bin/python scripts/clutter_pairs_figure.py DATA --variant don-soft --graph G.npz \
        --out docs/images/clutter_pairs.png
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import torch  # noqa: E402
import tyro  # noqa: E402

from cadon_viz.data import Dataset  # noqa: E402
from cadon_viz.model.network import NetworkConfig  # noqa: E402
from cadon_viz.train.config import ClutterConfig, TrainConfig  # noqa: E402
from cadon_viz.train.variants import VariantContext, make_variant, step_random  # noqa: E402


def main(data: Path, out: Path = Path("docs/images/clutter_pairs.png"), variant: str = "don",
         graph: Path | None = None, rows: int = 3, augment: bool = True) -> None:
    """Draws ``rows`` synthetic clutter pairs of the recipe's sampler into ``out``."""
    config = TrainConfig(height=120, width=160, augment=augment, graph=graph,
                         network=NetworkConfig(backbone="resnet18", imagenet=False),
                         clutter=ClutterConfig(synthetic=1.0, background_margin=2.0))
    config = dataclasses.replace(config)
    sampler = make_variant(variant, VariantContext(Dataset.open(data), config,
                                                   torch.device("cpu")))
    fig, axes = plt.subplots(rows, 2, figsize=(8, 3 * rows), squeeze=False)
    for r in range(rows):
        batch = sampler.sample(r, step_random(0, r, 0, torch.device("cpu")))
        p = batch.images.shape[0] // (3 if variant.startswith("don-soft") else 2)
        terms = {t.name: t for t in batch.terms}
        for side, ax in enumerate(axes[r]):
            ax.imshow(batch.images[side * p].permute(1, 2, 0).numpy())
            ax.axis("off")
        m, n = terms["match"], terms["nonmatch_pasted"]
        axes[r, 0].scatter(m.uv_a[:40, 0], m.uv_a[:40, 1], s=4, c="lime")
        axes[r, 1].scatter(m.uv_b[:40, 0], m.uv_b[:40, 1], s=4, c="lime")
        w = n.weight[:200].numpy() if n.weight is not None else 1.0
        axes[r, 1].scatter(n.uv_b[:200, 0], n.uv_b[:200, 1], s=3, c=w, cmap="Reds", vmin=0,
                           vmax=1)
        axes[r, 0].set_title(f"A: {batch.info['frames'][0][0]}", fontsize=8)
        axes[r, 1].set_title("B with pasted objects", fontsize=8)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    print(out)


if __name__ == "__main__":
    tyro.cli(main)
