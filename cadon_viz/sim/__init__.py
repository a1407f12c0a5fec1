"""The simulator: presets of objects, the robot's capture of single-object sequences and
cluttered scenes, and the ground truth it records (docs/simulation.md).
"""

from cadon_viz.registry import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(__name__, {
    "capture_scene": "capture",
    "Preset": "presets",
    "generate_dataset": "presets",
    "get_preset": "presets",
})
