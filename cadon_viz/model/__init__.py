"""The descriptor network: its model, its loss, its checkpoints, and the maths of a query.

Load a trained run or a shipped checkpoint with :class:`DescriptorModel`, describe images, and
find the best match of a clicked descriptor in another image (docs/api.md).
"""

from cadon_viz.registry import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(__name__, {
    "CheckpointError": "checkpoint",
    "DescriptorModel": "infer",
    "DenseObjectNet": "network",
    "NetworkConfig": "network",
    "best_match": "query",
    "descriptor_at": "query",
    "distance_heatmap": "query",
    "distance_image": "query",
    "pixel_to_world": "query",
})
