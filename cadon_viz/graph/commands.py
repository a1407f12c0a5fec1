"""``cadon-viz graph``."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Literal

import tyro


def graph(
    dataset: tyro.conf.Positional[Path],
    featuriser: str = "shape-colour",
    out: Path = Path("graph.npz"),
    weights: Path | None = None,
    crop_size: int | None = None,
    batch_size: int = 32,
    max_frames: int | None = None,
    n_local: int = 5,
    n_global: int = 300,
    lam: float = 0.1,
    w_plus: Literal["count", "cooccurrence", "intersection"] = "count",
    scale: Literal["rms", "none"] = "none",
    walk_p: float = 0.0,
    walk_length: int = 1,
    negatives: Literal["confidence", "complement"] = "confidence",
    negative_power: float = 6.0,
    discover: Literal["louvain", "greedy", "hdbscan", "none"] = "louvain",
    include_test: bool = False,
    seed: int = 0,
    device: str = "cpu",
    quiet: bool = False,
) -> int:
    """Builds the similarity graph of a dataset's training sequences and saves it (.npz).

    One node per single-object sequence of the training split (what `cadon-viz train`
    builds its graph over). Prints the number of classes found without K and, when the
    scenes carry categories, the graph's diagnostics against them (edge precision, where
    walk positives and negatives land, class purity); the last line is JSON, and the same
    figures are stored in the graph file.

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
        w_plus: Definition of W+: count (frame pairs sharing a global cluster, the paper's),
            cooccurrence (that count / (n_i n_j)) or intersection.
        scale: Feature scaling before W- (none: the paper's; rms: unit mean variance).
        walk_p: Share of DON+Soft negatives drawn from the similar walk (0: none).
        walk_length: Steps of the similar walk.
        negatives: Dissimilar draw: confidence (in proportion to c^negative_power) or
            complement (in proportion to 1 - P^L, the paper's 1 - p).
        negative_power: Power of the confidence in the confidence draw.
        discover: Class discovery without K run on the graph (none to skip).
        include_test: Also make nodes of the test split's sequences (for the app; training
            never sees them).
        seed: Seed of every random choice.
        device: Torch device of the featuriser.
        quiet: No progress bars.
    """
    from tqdm import tqdm

    from cadon_viz.data import Dataset, DatasetError
    from cadon_viz.graph.classes import agreement, discover_classes
    from cadon_viz.graph.diagnostics import graph_diagnostics
    from cadon_viz.graph.features import (
        FeaturiserConfig,
        FeaturiserError,
        featurise_sequences,
        make_featuriser,
        training_sequences,
    )
    from cadon_viz.graph.similarity import GraphConfig, build_similarity_graph

    try:
        config = GraphConfig(
            n_local=n_local, n_global=n_global, lam=lam, w_plus=w_plus, scale=scale,
            walk_p=walk_p, walk_length=walk_length, negatives=negatives,
            negative_power=negative_power, seed=seed,
        )
    except ValueError as e:
        print(f"ERROR bad graph option: {e}")
        return 1
    if batch_size < 1 or (max_frames is not None and max_frames < 1):
        print("ERROR --batch-size and --max-frames must be >= 1")
        return 1
    try:
        scenes = training_sequences(Dataset.open(dataset).scenes, include_test)
        if not scenes:
            print(f"ERROR {dataset}: no single_object training sequences with frames to "
                  "build a graph from")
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
        result = dataclasses.replace(result, classes=found.labels, classes_method=discover)
        if any(label is not None for label in frames.labels):
            print(f"{discover}: {agreement(found.labels, frames.labels)}")
        else:
            print(f"{discover}: {found.n_classes} classes found (no ground-truth categories)")
    result = dataclasses.replace(result, diagnostics=graph_diagnostics(result))
    try:
        result.save(out)
    except OSError as e:
        print(f"ERROR {out}: cannot write the graph ({e.strerror or e})")
        return 1
    print(f"wrote {out}")
    print(json.dumps({"graph": str(out), **result.diagnostics}, sort_keys=True))
    return 0
