"""The similarity graph of a class-aware training run: built (or loaded) once, then mapped
onto the sampler's training sequences.

The build is the graph pipeline (``cadon_viz.graph.pipeline``, as ``cadon-viz graph`` runs
it) with the run's :class:`~cadon_viz.train.config.ClassAwareConfig`: its featuriser, at most
``max_frames`` frames per sequence, Louvain classes and diagnostics, kept as the run's
``graph.npz``.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from cadon_viz.data import Scene
from cadon_viz.graph.config import GraphConfig, with_walk
from cadon_viz.graph.features import FeaturiserConfig, SequenceFeatures
from cadon_viz.graph.pipeline import GraphRecipe, built_alike, featurise, run_graph_pipeline
from cadon_viz.graph.store import SimilarityGraph
from cadon_viz.train.config import ClassAwareConfig

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class TrainingGraph:
    """A graph with the node of every training sequence.

    Attributes:
        graph: The similarity graph.
        node_of_scene: ``(n_scenes,)`` graph node of each training sequence.
        scene_of_node: ``(n_nodes,)`` training sequence of each node, -1 if none.
        features: Per-frame features the graph was built from (None when loaded).
    """

    graph: SimilarityGraph
    node_of_scene: np.ndarray
    scene_of_node: np.ndarray
    features: SequenceFeatures | None = None


def _align(graph: SimilarityGraph, scenes: list[Scene], source: str,
           walk: GraphConfig | None = None) -> TrainingGraph:
    """Maps the graph onto the training sequences; ``walk`` replaces its walk settings.

    Raises:
        ValueError: when a training sequence has no node, or a node is not a training
            sequence (a graph built with ``--include-test`` or for another dataset).
    """
    index = {name: i for i, name in enumerate(graph.names)}
    missing = [s.name for s in scenes if s.name not in index]
    if missing:
        raise ValueError(f"{source}: the graph has no node for training sequence(s) "
                         f"{', '.join(missing[:5])}; rebuild it for this dataset")
    extra = sorted(set(graph.names) - {s.name for s in scenes})
    if extra:
        raise ValueError(f"{source}: the graph has nodes that are not training sequences "
                         f"({', '.join(extra[:5])}); build it without --include-test, for "
                         "this dataset's training split")
    if walk is not None:
        graph = replace(graph, config=with_walk(graph.config, walk))
    node_of_scene = np.array([index[s.name] for s in scenes], dtype=np.int64)
    scene_of_node = np.full(len(graph.names), -1, dtype=np.int64)
    scene_of_node[node_of_scene] = np.arange(len(scenes))
    return TrainingGraph(graph, node_of_scene, scene_of_node)


def _recipe(name: str, config: ClassAwareConfig, seed: int, device: str) -> GraphRecipe:
    """The run's graph recipe with the featuriser ``name`` (the run's weights file, seed,
    device and ``max_frames``; Louvain classes)."""
    return GraphRecipe(
        featuriser=name,
        featuriser_config=FeaturiserConfig(seed=seed, weights=config.featuriser_weights,
                                           device=device),
        graph=replace(config.graph, seed=seed), max_frames=config.max_frames,
        discover="louvain",
    )


def _frame_features(graph: SimilarityGraph, scenes: list[Scene], config: ClassAwareConfig,
                    seed: int, device: str) -> SequenceFeatures | None:
    """The per-frame features a loaded graph was built from, computed again with its own
    featuriser; None (with a log line) when they cannot be, or cover other frames."""
    from cadon_viz.errors import UserError

    log.info("featurising %d sequences with %s", len(scenes), graph.featuriser)
    try:
        feats = featurise(scenes, _recipe(graph.featuriser, config, seed, device))
    except (UserError, ValueError, OSError, KeyError, TypeError) as e:
        log.info("the loaded graph's frame features cannot be recomputed (%s): using its "
                 "local centroids", e)
        return None
    order = [list(graph.names).index(n) for n in feats.names]
    if not np.array_equal(np.asarray(order)[feats.sequence], graph.frame_sequence):
        log.info("the loaded graph was built from other frames (--class-aware.max-frames "
                 "%d here): using its local centroids", config.max_frames)
        return None
    return feats


def training_graph(
    scenes: list[Scene], config: ClassAwareConfig, graph_path: Path | None, seed: int,
    save_to: Path | None = None, device: str = "cpu", features: bool = False,
) -> TrainingGraph:
    """Loads ``graph_path``, or builds the graph of ``scenes`` (and saves it to ``save_to``).

    With ``features``, a loaded graph comes with the per-frame features it was built from,
    recomputed with its featuriser where that can be done (DON+Hard's projection net trains
    on them, as it does on a graph the run builds itself).
    """
    recipe = _recipe(config.featuriser, config, seed, device)
    if graph_path is not None:  # the file's graph, walked with this run's settings
        loaded = _align(SimilarityGraph.load(graph_path), scenes, str(graph_path),
                        recipe.graph)
        feats = (_frame_features(loaded.graph, scenes, config, seed, device)
                 if features and loaded.graph.featuriser else None)
        return loaded if feats is None else replace(loaded, features=feats)
    kept = None
    if save_to is not None and Path(save_to).is_file():
        try:  # a resumed run reuses the graph it built before, if built the same way
            kept = _align(SimilarityGraph.load(save_to), scenes, str(save_to), recipe.graph)
        except ValueError:
            log.info("rebuilding %s: it is unreadable or does not cover the training "
                     "sequences", save_to)
    log.info("featurising %d sequences with %s", len(scenes), config.featuriser)
    feats = featurise(scenes, recipe)
    if kept is not None:
        if built_alike(kept.graph, feats, recipe):
            return TrainingGraph(kept.graph, kept.node_of_scene, kept.scene_of_node, feats)
        log.info("rebuilding %s: it was built with other settings", save_to)
    built = run_graph_pipeline(
        scenes, recipe, save_to, features=feats,
        on_built=lambda b: log.info("graph: %s", json.dumps(b.graph.diagnostics,
                                                            sort_keys=True)),
    )
    aligned = _align(built.graph, scenes, "built graph")
    return TrainingGraph(aligned.graph, aligned.node_of_scene, aligned.scene_of_node,
                         built.features)
