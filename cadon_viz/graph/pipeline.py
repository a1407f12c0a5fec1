"""The graph pipeline: featurise the sequences, build the similarity graph, find its classes
without K, measure it (diagnostics), save it.

``cadon-viz graph`` runs it over a dataset's training sequences and prints what it found;
training runs it for the class-aware variants and keeps the graph in the run folder (a
resumed run first asks :func:`built_alike` whether the graph it kept can be reused).
Ground-truth categories, where scenes carry them, enter the diagnostics only (a report).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from cadon_viz.data import Scene
from cadon_viz.errors import OutputError
from cadon_viz.graph.classes import discover_classes
from cadon_viz.graph.config import DiscoverKind, GraphConfig, same_build
from cadon_viz.graph.diagnostics import graph_diagnostics
from cadon_viz.graph.features import (
    FeaturiserConfig,
    SequenceFeatures,
    featurise_sequences,
    make_featuriser,
)
from cadon_viz.graph.kmeans import Progress
from cadon_viz.graph.similarity import build_similarity_graph
from cadon_viz.graph.store import SimilarityGraph


@dataclass(frozen=True)
class GraphRecipe:
    """How a graph is made from sequences.

    Attributes:
        featuriser: Registered featuriser name (see ``features.FEATURISERS``).
        featuriser_config: The featuriser's seed, weights file, crop, batch and device.
        graph: Build and walk parameters (its seed also seeds the class discovery).
        max_frames: Frames featurised per sequence, evenly spread (None: all).
        discover: Class discovery without K run on the graph (``none`` to skip).
    """

    featuriser: str = "shape-colour"
    featuriser_config: FeaturiserConfig = field(default_factory=FeaturiserConfig)
    graph: GraphConfig = field(default_factory=GraphConfig)
    max_frames: int | None = None
    discover: DiscoverKind = "louvain"


@dataclass(frozen=True, eq=False)
class BuiltGraph:
    """What the pipeline made.

    Attributes:
        graph: The graph, with its classes (unless ``discover`` is ``none``) and diagnostics.
        features: The per-frame features it was built from.
    """

    graph: SimilarityGraph
    features: SequenceFeatures


def featurise(scenes: Sequence[Scene], recipe: GraphRecipe,
              progress: Callable[[int], None] | None = None) -> SequenceFeatures:
    """The per-frame features of ``scenes`` by the recipe's featuriser.

    Args:
        scenes: The sequences, one graph node each, in this order.
        recipe: Featuriser, its options and ``max_frames``.
        progress: Called with the number of frames just featurised.

    Raises:
        FeaturiserError: for an unknown featuriser or one that cannot be built;
            DatasetError: for an unreadable frame.
    """
    featuriser = make_featuriser(recipe.featuriser, recipe.featuriser_config)
    return featurise_sequences(scenes, featuriser, recipe.featuriser_config.batch_size,
                               recipe.max_frames, progress)


def with_diagnostics(graph: SimilarityGraph,
                     discover: DiscoverKind = "louvain") -> SimilarityGraph:
    """The graph with its classes found without K (seeded by ``graph.config.seed``;
    ``none``: no classes) and its diagnostics recorded."""
    if discover != "none":
        found = discover_classes(graph.W, graph.W_minus, discover, graph.config.seed)
        graph = replace(graph, classes=found.labels, classes_method=discover)
    return replace(graph, diagnostics=graph_diagnostics(graph))


def finished_graph(features: SequenceFeatures, recipe: GraphRecipe,
                   progress: Progress | None = None) -> SimilarityGraph:
    """The graph of ``features`` with its classes found without K and its diagnostics."""
    return with_diagnostics(build_similarity_graph(
        features.features, features.sequence, features.names, features.labels,
        features.objects, recipe.graph, recipe.featuriser, progress,
    ), recipe.discover)


def built_alike(graph: SimilarityGraph, features: SequenceFeatures,
                recipe: GraphRecipe) -> bool:
    """Whether ``graph`` is what ``recipe`` builds from ``features`` (walk settings aside)."""
    return (same_build(graph.config, recipe.graph) and graph.featuriser == recipe.featuriser
            and np.array_equal(graph.frame_sequence, features.sequence))


def save_graph_file(graph: SimilarityGraph, path: Path) -> None:
    """Saves ``graph`` to ``path`` atomically.

    Raises:
        OutputError: ``<path>: cannot write the graph (<reason>)``.
    """
    try:
        graph.save(path)
    except OSError as e:
        raise OutputError(f"{path}: cannot write the graph ({e.strerror or e})") from None


def run_graph_pipeline(
    scenes: Sequence[Scene],
    recipe: GraphRecipe,
    out: Path | None = None,
    features: SequenceFeatures | None = None,
    frame_progress: Callable[[int], None] | None = None,
    build_progress: Progress | None = None,
    on_built: Callable[[BuiltGraph], None] | None = None,
) -> BuiltGraph:
    """Featurises ``scenes``, builds the graph, finds its classes, measures it, saves it.

    Args:
        scenes: The sequences, one node each (e.g. ``features.training_sequences``).
        recipe: Featuriser, graph parameters, frames per sequence, class discovery.
        out: Where to save the graph (None: not saved).
        features: The per-frame features of ``scenes`` by this recipe, when computed already
            (then they are not computed again).
        frame_progress: Called with the number of frames just featurised.
        build_progress: ``(stage, done, total)`` callback of the graph build.
        on_built: Called with the finished graph before it is saved.

    Raises:
        FeaturiserError, DatasetError: when the frames cannot be featurised;
            OutputError: when ``out`` cannot be written.
    """
    if features is None:
        features = featurise(scenes, recipe, frame_progress)
    built = BuiltGraph(finished_graph(features, recipe, build_progress), features)
    if on_built is not None:
        on_built(built)
    if out is not None:
        save_graph_file(built.graph, out)
    return built
