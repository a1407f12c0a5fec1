"""``cadon-viz graph``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import tyro

from cadon_viz.graph.config import DiscoverKind, GraphConfig

DEFAULT_GRAPH = GraphConfig()


def graph(
    dataset: tyro.conf.Positional[Path],
    featuriser: str = "shape-colour",
    out: Path = Path("graph.npz"),
    weights: Path | None = None,
    crop_size: int | None = None,
    batch_size: int = 32,
    max_frames: int | None = None,
    config: Annotated[GraphConfig, tyro.conf.arg(name="")] = DEFAULT_GRAPH,
    discover: DiscoverKind = "louvain",
    include_test: bool = False,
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
        config: The graph's build and walk parameters (its seed seeds every random choice,
            the featuriser's included).
        discover: Class discovery without K run on the graph (none to skip).
        include_test: Also make nodes of the test split's sequences (for the app; training
            never sees them).
        device: Torch device of the featuriser.
        quiet: No progress bars.
    """
    from tqdm import tqdm

    from cadon_viz.data import Dataset, DatasetError
    from cadon_viz.errors import OutputError
    from cadon_viz.graph.classes import agreement
    from cadon_viz.graph.features import FeaturiserConfig, FeaturiserError, training_sequences
    from cadon_viz.graph.pipeline import BuiltGraph, GraphRecipe, run_graph_pipeline

    if batch_size < 1 or (max_frames is not None and max_frames < 1):
        print("ERROR --batch-size and --max-frames must be >= 1")
        return 1
    recipe = GraphRecipe(
        featuriser=featuriser,
        featuriser_config=FeaturiserConfig(seed=config.seed, weights=weights,
                                           crop_size=crop_size, batch_size=batch_size,
                                           device=device),
        graph=config, max_frames=max_frames, discover=discover,
    )
    try:
        scenes = training_sequences(Dataset.open(dataset).scenes, include_test)
    except DatasetError as e:
        print(f"ERROR {e}")
        return 1
    if not scenes:
        print(f"ERROR {dataset}: no single_object training sequences with frames to build a "
              "graph from")
        return 1
    total = sum(min(len(s), max_frames or len(s)) for s in scenes)
    feature_bar = tqdm(total=total, desc=f"features ({featuriser})", unit="frame",
                       disable=quiet)
    bars: dict[str, tqdm] = {}

    def progress(stage: str, done: int, count: int) -> None:
        feature_bar.close()  # the build reports once every frame is featurised
        if quiet:
            return
        if stage not in bars:
            bars[stage] = tqdm(total=count, desc=stage, leave=False)
        bars[stage].n = done
        bars[stage].refresh()

    def summary(built: BuiltGraph) -> None:
        for stage_bar in bars.values():
            stage_bar.close()
        result, frames = built.graph, built.features
        n = len(result)
        edges = int((result.W > 0).sum() // 2)
        print(f"{n} sequences, {len(frames.sequence)} frames, {frames.features.shape[1]}-d "
              f"features, {edges} of {n * (n - 1) // 2} pairs with W > 0")
        if discover == "none":
            return
        if any(label is not None for label in frames.labels):
            print(f"{discover}: {agreement(result.classes, frames.labels)}")
        else:
            print(f"{discover}: {int(result.classes.max()) + 1 if n else 0} classes found "
                  "(no ground-truth categories)")

    try:
        built = run_graph_pipeline(scenes, recipe, out, frame_progress=feature_bar.update,
                                   build_progress=progress, on_built=summary)
    except (DatasetError, FeaturiserError, OutputError) as e:
        print(f"ERROR {e}")
        return 1
    finally:
        feature_bar.close()
        for stage_bar in bars.values():
            stage_bar.close()
    print(f"wrote {out}")
    print(json.dumps({"graph": str(out), **built.graph.diagnostics}, sort_keys=True))
    return 0
