"""The similarity graph of a class-aware training run: built (or loaded) once, then mapped
onto the sampler's training sequences.

Kept import-light: :class:`ClassAwareConfig` is part of the training configuration.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from cadon_viz.graph.config import GraphConfig, same_build, with_walk

if TYPE_CHECKING:
    from cadon_viz.data import Scene
    from cadon_viz.graph.store import SimilarityGraph

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ClassAwareConfig:
    """Settings of the class-aware variants (ignored by ``don``).

    Attributes:
        featuriser: Frame featuriser of the similarity graph (see ``cadon-viz graph --help``).
        featuriser_weights: Weights file for featurisers that take one.
        max_frames: Frames featurised per sequence (evenly spread).
        classes: K, the number of classes DON+Hard's K-means forms (the protocol uses the
            number of categories).
        projection_steps: Training steps of DON+Hard's projection net.
        own_positive: Share of DON+Hard's projection-net triplets whose positive is another
            frame of the anchor's own sequence (the rest walk the graph).
        soft_weight: Scale of DON+Soft's cross-sequence term ``c L_nonmatch(A, N)`` against
            the DON terms (the paper's loss: 1).
        separate_negatives: Run DON+Soft's negative images through the network in a pass of
            their own, so BatchNorm's statistics of the anchor pair are those of plain DON.
        soft_normalise: What DON+Soft's cross-sequence hinge divides by: ``hard`` (the
            paper's: its hard pairs, so it keeps full strength while any pair is inside the
            margin) or ``all`` (all its pairs, so it fades as the objects separate).
        soft_warmup: Steps over which DON+Soft's cross-sequence term ramps linearly from 0
            to ``soft_weight`` (0: full weight from the first step).
        graph: The similarity graph's build and walk parameters (lambda, N_l, N_g, the W+
            kind, the walk's p and length, the negative draw); the seed is the run's.
    """

    featuriser: str = "shape-colour"
    featuriser_weights: Path | None = None
    max_frames: int | None = 50
    classes: int = 2
    projection_steps: int = 500
    own_positive: float = 0.5
    soft_weight: float = 1.0
    separate_negatives: bool = False
    soft_normalise: Literal["hard", "all"] = "hard"
    soft_warmup: int = 0
    graph: GraphConfig = field(default_factory=GraphConfig)

    def __post_init__(self) -> None:
        if self.classes < 1:
            raise ValueError(f"class_aware.classes must be >= 1, got {self.classes}")
        if self.projection_steps < 1:
            raise ValueError(
                f"class_aware.projection_steps must be >= 1, got {self.projection_steps}")
        if not 0.0 <= self.own_positive <= 1.0:
            raise ValueError(f"class_aware.own_positive must lie in [0, 1], got "
                             f"{self.own_positive}")
        if not self.soft_weight >= 0:
            raise ValueError(f"class_aware.soft_weight must be >= 0, got {self.soft_weight}")
        if self.soft_normalise not in ("hard", "all"):
            raise ValueError(f"class_aware.soft_normalise must be 'hard' or 'all', got "
                             f"{self.soft_normalise!r}")
        if self.soft_warmup < 0:
            raise ValueError(f"class_aware.soft_warmup must be >= 0, got {self.soft_warmup}")
        if self.max_frames is not None and self.max_frames < 1:
            raise ValueError(f"class_aware.max_frames must be >= 1, got {self.max_frames}")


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
    features: object | None = None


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


def with_diagnostics(graph: SimilarityGraph) -> SimilarityGraph:
    """The graph with classes found without K (Louvain) and its diagnostics recorded.

    Ground-truth categories, where scenes carry them, enter only the diagnostics (a report).
    """
    from cadon_viz.graph.classes import discover_classes
    from cadon_viz.graph.diagnostics import graph_diagnostics

    found = discover_classes(graph.W, graph.W_minus, "louvain", graph.config.seed)
    graph = replace(graph, classes=found.labels, classes_method="louvain")
    return replace(graph, diagnostics=graph_diagnostics(graph))


def _featurise(name: str, scenes: list[Scene], config: ClassAwareConfig, seed: int,
               device: str):
    """The per-frame features of ``scenes`` by the featuriser ``name`` (the run's weights
    file, seed and ``max_frames``)."""
    from cadon_viz.graph.features import FeaturiserConfig, featurise_sequences, make_featuriser

    featuriser = make_featuriser(
        name, FeaturiserConfig(seed=seed, weights=config.featuriser_weights, device=device))
    log.info("featurising %d sequences with %s", len(scenes), name)
    return featurise_sequences(scenes, featuriser, max_frames=config.max_frames)


def _frame_features(graph: SimilarityGraph, scenes: list[Scene], config: ClassAwareConfig,
                    seed: int, device: str):
    """The per-frame features a loaded graph was built from, computed again with its own
    featuriser; None (with a log line) when they cannot be, or cover other frames."""
    from cadon_viz.errors import UserError

    try:
        feats = _featurise(graph.featuriser, scenes, config, seed, device)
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
    from cadon_viz.graph.similarity import build_similarity_graph
    from cadon_viz.graph.store import SimilarityGraph

    wanted = replace(config.graph, seed=seed)
    if graph_path is not None:  # the file's graph, walked with this run's settings
        loaded = _align(SimilarityGraph.load(graph_path), scenes, str(graph_path), wanted)
        feats = (_frame_features(loaded.graph, scenes, config, seed, device)
                 if features and loaded.graph.featuriser else None)
        return loaded if feats is None else replace(loaded, features=feats)
    kept = None
    if save_to is not None and Path(save_to).is_file():
        try:  # a resumed run reuses the graph it built before, if built the same way
            kept = _align(SimilarityGraph.load(save_to), scenes, str(save_to), wanted)
        except ValueError:
            log.info("rebuilding %s: it is unreadable or does not cover the training "
                     "sequences", save_to)
    feats = _featurise(config.featuriser, scenes, config, seed, device)
    if kept is not None:
        g = kept.graph
        if (same_build(g.config, wanted) and g.featuriser == config.featuriser
                and np.array_equal(g.frame_sequence, feats.sequence)):
            return TrainingGraph(g, kept.node_of_scene, kept.scene_of_node, feats)
        log.info("rebuilding %s: it was built with other settings", save_to)
    graph = build_similarity_graph(
        feats.features, feats.sequence, feats.names, feats.labels, feats.objects,
        wanted, featuriser=config.featuriser,
    )
    graph = with_diagnostics(graph)
    log.info("graph: %s", json.dumps(graph.diagnostics, sort_keys=True))
    if save_to is not None:
        graph.save(save_to)
    aligned = _align(graph, scenes, "built graph")
    return TrainingGraph(aligned.graph, aligned.node_of_scene, aligned.scene_of_node, feats)
