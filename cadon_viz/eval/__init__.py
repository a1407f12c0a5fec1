"""Evaluation: the keypoint benchmark, correspondence errors with intervals, where clicks
land, class discovery scores, TSNE and the report (docs/keypoints.md, docs/results/).
"""

from cadon_viz.registry import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(__name__, {
    "build_benchmark": "benchmark",
    "evaluate": "correspondence",
    "bootstrap_intervals": "intervals",
    "paired_differences": "intervals",
    "landing": "landing",
    "sample_clicks": "landing",
    "build_report": "report",
})
