"""Training: the configs, the variants (DON, DON+Hard, DON+Soft and the +GT baselines),
synthetic clutter, and the loop (docs/training.md).
"""

from cadon_viz.registry import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(__name__, {
    "ClassAwareConfig": "config",
    "ClutterConfig": "config",
    "TrainConfig": "config",
    "TrainingError": "loop",
    "run_training": "loop",
    "VARIANTS": "variants",
    "Variant": "variants",
    "VariantContext": "variants",
    "make_variant": "variants",
    "register_variant": "variants",
})
