"""Cumulative error curves and their summary figures."""

from __future__ import annotations

import numpy as np

THRESHOLDS = (0.01, 0.02, 0.05, 0.10)
AUC_MAX = 0.10  # area under the CDF is taken over errors in [0, AUC_MAX]


def cdf(errors: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Fraction of ``errors`` that are ``<= t`` for each ``t`` in ``grid``."""
    e = np.sort(np.asarray(errors, dtype=np.float64))
    if e.size == 0:
        return np.zeros_like(grid, dtype=np.float64)
    return np.searchsorted(e, grid, side="right") / e.size


def area_under_cdf(errors: np.ndarray, max_error: float = AUC_MAX) -> float:
    """Area under the CDF on ``[0, max_error]``, divided by ``max_error`` (1 = all exact).

    Exact, not sampled: equals the mean over errors of ``max(0, 1 - e / max_error)``.
    """
    e = np.asarray(errors, dtype=np.float64)
    if e.size == 0:
        return float("nan")
    return float(np.mean(np.clip(1.0 - e / max_error, 0.0, 1.0)))


def summarise(errors: np.ndarray) -> dict[str, float]:
    """Fractions under each threshold, median, mean, area under the CDF and count."""
    e = np.asarray(errors, dtype=np.float64)
    out: dict[str, float] = {f"under_{t:.2f}": float(np.mean(e <= t)) if e.size else float("nan")
                             for t in THRESHOLDS}
    out["median"] = float(np.median(e)) if e.size else float("nan")
    out["mean"] = float(np.mean(e)) if e.size else float("nan")
    out[f"auc_{AUC_MAX:.2f}"] = area_under_cdf(e)
    out["pairs"] = int(e.size)
    return out


def metric_lines(metrics: dict) -> list[str]:
    """The lines ``eval correspondence`` prints of its metrics.json: each method's figures
    per target kind, then each paired difference within 0.05."""
    lines = []
    for kind, per_method in metrics.items():
        if kind == "paired":
            continue
        for name, m in per_method.items():
            lo, hi = m["ci95"]["under_0.05"]
            lines.append(f"{kind:30s} {name:24s} pairs={m['pairs']:5d} "
                         f"<0.05={m['under_0.05']:.3f} [{lo:.3f}, {hi:.3f}] "
                         f"median={m['median']:.4f} auc={m['auc_0.10']:.3f}")
            if "false_positives" in m:
                lines.append(f"{'':30s} {'':24s} false positives="
                             f"{m['false_positives']['mean']:.4f} (object pixels "
                             f"{m['false_positives_masked']['mean']:.4f}) true-match distance="
                             f"{m['true_match_distance']['mean']:.3f} "
                             f"3D={m['error_3d_cm']['median']:.1f} cm (means; 3D median)")
    for kind, table in metrics.get("paired", {}).items():
        for label, d in table.items():
            f = d["under_0.05"]
            lines.append(f"{kind:30s} {label:24s} <0.05 difference {f['difference']:+.3f} "
                         f"[{f['low']:+.3f}, {f['high']:+.3f}] (paired, same pairs)")
    return lines
