"""``cadon-viz graph``."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import tyro


def graph(
    dataset: tyro.conf.Positional[Path],
    featuriser: str = "raw",
    out: Path = Path("graph.npz"),
    weights: Path | None = None,
    crop_size: int | None = None,
    batch_size: int = 32,
    max_frames: int | None = None,
    n_local: int = 5,
    n_global: int = 300,
    lam: float = 0.1,
    w_plus: Literal["cooccurrence", "intersection"] = "cooccurrence",
    scale: Literal["rms", "none"] = "rms",
    discover: Literal["louvain", "greedy", "hdbscan", "none"] = "louvain",
    seed: int = 0,
    device: str = "cpu",
    quiet: bool = False,
) -> int:
    """Builds the similarity graph of a dataset's training sequences and saves it (.npz).

    One node per single-object scene. Prints the number of classes found without K and,
    when the scenes carry categories, their agreement with the ground truth.

    Args:
        dataset: Dataset folder in the Dense Object Nets layout.
        featuriser: Frame featuriser: raw, resnet50-random, resnet50-imagenet, ...
        out: Output graph file.
        weights: Weights file for featurisers that need one (e.g. ImageNet ResNet-50).
        crop_size: Object crop side in pixels (default: the featuriser's own).
        batch_size: Frames per forward pass.
        max_frames: Use at most this many evenly spread frames per sequence.
        n_local: Local K-means clusters per sequence (N_l).
        n_global: Global K-means clusters over all frames (N_g).
        lam: Weight of W+ in W = max(lam W+ - W-, 0).
        w_plus: Definition of W+ from the global-cluster histograms.
        scale: Feature scaling before W- (rms: unit mean variance per dimension).
        discover: Class discovery without K run on the graph (none to skip).
        seed: Seed of every random choice.
        device: Torch device of the featuriser.
        quiet: No progress bars.
    """
    from tqdm import tqdm

    from cadon_viz.data import Dataset, DatasetError
    from cadon_viz.graph.classes import agreement, discover_classes
    from cadon_viz.graph.features import (
        FeaturiserConfig,
        FeaturiserError,
        featurise_sequences,
        make_featuriser,
        training_sequences,
    )
    from cadon_viz.graph.similarity import GraphConfig, build_similarity_graph

    try:
        scenes = training_sequences(Dataset.open(dataset).scenes)
        if not scenes:
            print(f"ERROR {dataset}: no single_object scenes with frames to build a graph from")
            return 1
        feat = make_featuriser(
            featuriser,
            FeaturiserConfig(
                seed=seed, weights=weights, crop_size=crop_size, batch_size=batch_size,
                device=device,
            ),
        )
        total = sum(min(len(s), max_frames or len(s)) for s in scenes)
        with tqdm(total=total, desc=f"features ({featuriser})", unit="frame", disable=quiet) as bar:
            frames = featurise_sequences(scenes, feat, batch_size, max_frames, bar.update)
    except (DatasetError, FeaturiserError) as e:
        print(f"ERROR {e}")
        return 1

    bars: dict[str, tqdm] = {}

    def progress(stage: str, done: int, count: int) -> None:
        if quiet:
            return
        if stage not in bars:
            bars[stage] = tqdm(total=count, desc=stage, leave=False)
        bars[stage].n = done
        bars[stage].refresh()

    config = GraphConfig(
        n_local=n_local, n_global=n_global, lam=lam, w_plus=w_plus, scale=scale, seed=seed
    )
    result = build_similarity_graph(
        frames.features, frames.sequence, frames.names, frames.labels, frames.objects,
        config, featuriser, progress,
    )
    for bar in bars.values():
        bar.close()
    n = len(result)
    edges = int((result.W > 0).sum() // 2)
    print(
        f"{n} sequences, {len(frames.sequence)} frames, {frames.features.shape[1]}-d features, "
        f"{edges} of {n * (n - 1) // 2} pairs with W > 0"
    )
    if discover != "none":
        found = discover_classes(result.W, result.W_minus, discover, seed)
        import dataclasses

        result = dataclasses.replace(result, classes=found.labels, classes_method=discover)
        if any(label is not None for label in frames.labels):
            print(f"{discover}: {agreement(found.labels, frames.labels)}")
        else:
            print(f"{discover}: {found.n_classes} classes found (no ground-truth categories)")
    result.save(out)
    print(f"wrote {out}")
    return 0
