"""Summary figures of DON's measures (:mod:`cadon_viz.eval.measures`) in ``metrics.json``.

Each measure of every method gets its mean and median with 95% bootstrap intervals that
resample the query keypoints (the clusters of :func:`cadon_viz.eval.intervals.query_clusters`,
the same resamples as the pixel-error figures), and every method its paired difference to the
reference on the same pairs. Pairs where a measure is undefined (NaN: no depth under the
match for the 3D error, no mask for the masked variant) are left out of that measure; a
paired difference uses the pairs where both methods have it.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from cadon_viz.eval.intervals import (
    Statistic,
    paired_percentiles,
    percentile_intervals,
    same_pairs,
    weighted_median,
)

MEASURES: dict[str, str] = {
    "false_positives": "fraction of false positives (whole image)",
    "false_positives_masked": "fraction of false positives (object pixels)",
    "true_match_distance": "descriptor distance to the true match",
    "error_3d_cm": "3D error of the best match (cm)",
}
"""Key in ``metrics.json`` -> what it measures (one value per pair)."""


def _mean(e: np.ndarray, w: np.ndarray) -> np.ndarray:
    return (w * e).sum(-1) / w.sum(-1)


STATS: dict[str, Statistic] = {"mean": _mean, "median": weighted_median}


def _finite(values: np.ndarray, clusters: np.ndarray | None, keep: np.ndarray | None = None
            ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """The finite values (where ``keep`` also holds), their clusters, and the mask used."""
    v = np.asarray(values, dtype=np.float64)
    ok = np.isfinite(v) if keep is None else np.isfinite(v) & keep
    return v[ok], None if clusters is None else np.asarray(clusters)[ok], ok


def measure_summary(values: np.ndarray, clusters: np.ndarray | None = None, seed: int = 0,
                    n_boot: int = 2000) -> dict[str, object]:
    """``{"mean", "median", "pairs", "ci95": {"mean": [lo, hi], "median": [lo, hi]}}``.

    Args:
        values: ``(P,)`` one measure per pair (NaN: undefined, left out).
        clusters: Optional ``(P,)`` query keypoint of each pair (resampled whole).
        seed: Seed of the bootstrap.
        n_boot: Bootstrap resamples.
    """
    v, c, _ = _finite(values, clusters)
    if v.size == 0:
        nan = float("nan")
        return {"mean": nan, "median": nan, "pairs": 0,
                "ci95": {name: [nan, nan] for name in STATS}}
    return {"mean": float(v.mean()), "median": float(np.median(v)), "pairs": int(v.size),
            "ci95": percentile_intervals(v, STATS, 2.5, n_boot, seed, c)}


def paired_measure(values_a: np.ndarray, values_b: np.ndarray,
                   clusters: np.ndarray | None = None, seed: int = 0, n_boot: int = 2000
                   ) -> dict[str, dict[str, float]]:
    """``{"mean" | "median": {"difference", "low", "high"}}`` of ``B - A`` on the pairs where
    both are defined, resampled together.

    Raises:
        ValueError: if the two methods were not scored on the same number of pairs.
    """
    a, b = same_pairs(values_a, values_b, "measures")
    a, c, ok = _finite(a, clusters, np.isfinite(b))
    b = b[ok]
    if a.size == 0:
        nan = float("nan")
        return {name: {"difference": nan, "low": nan, "high": nan} for name in STATS}
    point = {"mean": b.mean() - a.mean(), "median": np.median(b) - np.median(a)}
    return paired_percentiles(a, b, STATS, point, 2.5, n_boot, seed, c)


def measure_values(result) -> dict[str, np.ndarray]:
    """``{measure key: (P,) values}`` of one correspondence ``MethodResult``."""
    return {"false_positives": result.false_positives,
            "false_positives_masked": result.false_positives_masked,
            "true_match_distance": result.true_distances,
            "error_3d_cm": np.asarray(result.errors_3d, dtype=np.float64) * 100.0}


def add_measures(metrics: Mapping[str, dict], paired: Mapping[str, dict],
                 results: Mapping[str, object], reference: str,
                 clusters: np.ndarray | None = None, seed: int = 0,
                 mask: np.ndarray | None = None) -> None:
    """Adds every measure's summary to each method's metrics (in place) and, where
    ``paired`` is given, its paired difference to ``reference`` under
    ``"<measure>_mean"`` and ``"<measure>_median"`` of each ``"M - reference"`` row.

    Args:
        metrics: ``{method: figures}`` of one target kind (gets a key per measure).
        paired: ``{"M - reference": differences}`` of that kind (rows get keys), or ``{}``.
        results: ``{method: MethodResult}`` of that kind.
        reference: The reference method's name.
        clusters: ``(P,)`` query keypoint of each pair.
        seed: Seed of the bootstrap.
        mask: Optional ``bool (P,)``: only these pairs (a split of the kind).
    """
    keep = slice(None) if mask is None else np.asarray(mask, dtype=bool)
    part = None if clusters is None else np.asarray(clusters)[keep]
    values = {name: {k: v[keep] for k, v in measure_values(r).items()}
              for name, r in results.items()}
    for name, per in values.items():
        if name in metrics:
            for key, v in per.items():
                metrics[name][key] = measure_summary(v, part, seed)
    if reference not in values:
        return
    for name, per in values.items():
        row = paired.get(f"{name} - {reference}")
        if row is None:
            continue
        for key, v in per.items():
            for stat, d in paired_measure(values[reference][key], v, part, seed).items():
                row[f"{key}_{stat}"] = d


def plot_measure_cdfs(results: Mapping[str, Mapping[str, object]], out_dir: Path
                      ) -> list[Path]:
    """One PNG per measure (``cdf_<measure>.png``), a panel per target kind, a CDF per method.

    Args:
        results: ``{target kind: {method: MethodResult}}``.
        out_dir: Folder for the figures.

    Returns:
        The figures written (a measure undefined on every pair gets none).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cadon_viz.eval.metrics import cdf

    written = []
    titles = {"single_object": "single-object targets", "multi_object": "multi-object targets"}
    values = {kind: {name: measure_values(r) for name, r in per.items()}
              for kind, per in results.items()}
    for key, label in MEASURES.items():
        finite = [v[key][np.isfinite(v[key])] for per in values.values() for v in per.values()]
        if not any(f.size for f in finite):
            continue
        top = max(float(np.percentile(f, 95)) for f in finite if f.size)
        grid = np.linspace(0.0, top if top > 0 else 1.0, 400)
        kinds = list(values)
        fig, axes = plt.subplots(1, len(kinds), figsize=(5.2 * len(kinds), 4.2), squeeze=False)
        for ax, kind in zip(axes[0], kinds, strict=True):
            for name, v in values[kind].items():
                f = v[key][np.isfinite(v[key])]
                ax.plot(grid, cdf(f, grid), label=f"{name} (n={f.size})")
            ax.set_title(titles.get(kind, kind))
            ax.set_xlabel(label)
            ax.set_ylabel("fraction of pairs")
            ax.set_xlim(grid[0], grid[-1])
            ax.set_ylim(0, 1)
            ax.grid(alpha=0.3)
            ax.legend(loc="lower right", fontsize=8)
        fig.tight_layout()
        out_dir.mkdir(parents=True, exist_ok=True)
        path = out_dir / f"cdf_{key}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
