"""The similarity graph over training sequences, and classes found from it (docs/graph.md).

Modules: ``features`` (frame featurisers and their registry), ``kmeans`` (batched local and
approximate global K-means), ``assignment`` (batched small assignment problems),
``similarity`` (W-, W+, W, confidence), ``store`` (``SimilarityGraph`` and its .npz file),
``pipeline`` (featurise, build, diagnose, save: what ``cadon-viz graph`` and training run),
``walks`` (random-walk sampler), ``classes`` (class discovery, agreement scores) and
``projection`` (DON+Hard projection net). The names below are imported on first use, so
that the command line stays fast.
"""

from cadon_viz.registry import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(__name__, {
    "agreement": "classes",
    "discover_classes": "classes",
    "GraphConfig": "config",
    "make_featuriser": "features",
    "run_graph_pipeline": "pipeline",
    "build_similarity_graph": "similarity",
    "GraphFileError": "store",
    "SimilarityGraph": "store",
    "load_graph": "store",
    "save_graph": "store",
})
