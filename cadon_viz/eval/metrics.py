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
