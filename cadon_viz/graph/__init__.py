"""graph stage: the similarity graph over training sequences (see docs/graph.md).

Modules: ``features`` (frame featurisers and their registry), ``kmeans`` (batched local and
approximate global K-means), ``assignment`` (batched small assignment problems),
``similarity`` (W-, W+, W, confidence; ``SimilarityGraph``), ``store`` (.npz save/load),
``walks`` (random-walk sampler), ``classes`` (class discovery, agreement scores) and
``projection`` (DON+Hard projection net). Nothing is imported here, so that the command
line stays fast.
"""
