"""Noise of the correspondence figures: bootstrap intervals over keypoint pairs, paired
differences between methods on the same pairs, and the spread over training seeds.

* :func:`bootstrap_intervals`: the percentile bootstrap (resampling the evaluation pairs with
  replacement) of the fraction under 0.05, the median error and the AUC.
* :func:`paired_differences`: ``B - A`` on the same pairs, resampled together, so the
  interval holds only the noise of the pair sample, not the difference between two samples.
* :func:`seed_spread`: mean, standard deviation, minimum and maximum over runs.

Every function is pure and seeded.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from cadon_viz.eval.metrics import AUC_MAX

Statistic = Callable[[np.ndarray], np.ndarray]


def _under(t: float) -> Statistic:
    return lambda e: (e <= t).mean(-1)


def _median(e: np.ndarray) -> np.ndarray:
    return np.median(e, axis=-1)


def _auc(e: np.ndarray) -> np.ndarray:
    return np.clip(1.0 - e / AUC_MAX, 0.0, 1.0).mean(-1)


STATISTICS: dict[str, Statistic] = {
    "under_0.05": _under(0.05),
    "median": _median,
    f"auc_{AUC_MAX:.2f}": _auc,
}
"""Name (as in :func:`cadon_viz.eval.metrics.summarise`) -> statistic over the last axis."""


def _resample(n: int, n_boot: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, n, size=(n_boot, n))


def bootstrap_intervals(errors: np.ndarray, n_boot: int = 2000, level: float = 0.95,
                        seed: int = 0) -> dict[str, list[float]]:
    """``{statistic: [low, high]}`` percentile intervals; NaN bounds for no errors."""
    e = np.asarray(errors, dtype=np.float64)
    if e.size == 0:
        return {name: [float("nan"), float("nan")] for name in STATISTICS}
    idx = _resample(e.size, n_boot, seed)
    tail = 100 * (1 - level) / 2
    out = {}
    for name, stat in STATISTICS.items():
        values = stat(e[idx])
        out[name] = [float(np.percentile(values, tail)), float(np.percentile(values, 100 - tail))]
    return out


def paired_differences(errors_a: np.ndarray, errors_b: np.ndarray, n_boot: int = 2000,
                       level: float = 0.95, seed: int = 0) -> dict[str, dict[str, float]]:
    """``{statistic: {"difference", "low", "high"}}`` of ``B - A`` on the same pairs.

    Raises:
        ValueError: if the two methods were not scored on the same number of pairs.
    """
    a = np.asarray(errors_a, dtype=np.float64)
    b = np.asarray(errors_b, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"paired errors need the same pairs, got {a.shape} and {b.shape}")
    out = {}
    if a.size == 0:
        return {name: {"difference": float("nan"), "low": float("nan"), "high": float("nan")}
                for name in STATISTICS}
    idx = _resample(a.size, n_boot, seed)
    tail = 100 * (1 - level) / 2
    for name, stat in STATISTICS.items():
        diffs = stat(b[idx]) - stat(a[idx])
        out[name] = {"difference": float(stat(b) - stat(a)),
                     "low": float(np.percentile(diffs, tail)),
                     "high": float(np.percentile(diffs, 100 - tail))}
    return out


def seed_spread(values: Sequence[float]) -> dict[str, float]:
    """Mean, standard deviation (ddof 1; 0 for one run), min, max and count of runs."""
    v = np.asarray(values, dtype=np.float64)
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
            "min": float(v.min()), "max": float(v.max()), "runs": int(v.size)}


def paired_table(errors: Mapping[str, np.ndarray], reference: str, n_boot: int = 2000,
                 seed: int = 0) -> dict[str, dict[str, dict[str, float]]]:
    """``{"M - reference": paired_differences(reference, M)}`` for every other method."""
    if reference not in errors:
        return {}
    return {f"{name} - {reference}": paired_differences(errors[reference], e, n_boot, seed=seed)
            for name, e in errors.items() if name != reference}


def kind_metrics(errors: Mapping[str, np.ndarray], metrics: Mapping[str, dict],
                 seed: int = 0) -> dict[str, dict]:
    """Each method's metrics with ``ci95`` bootstrap intervals added (a new dict)."""
    return {name: {**metrics[name], "ci95": bootstrap_intervals(errors[name], seed=seed)}
            for name in metrics}


def split_metrics(errors: Mapping[str, np.ndarray], mask: np.ndarray, seed: int = 0
                  ) -> dict[str, dict]:
    """Summary figures and intervals of every method on the pairs where ``mask`` holds."""
    from cadon_viz.eval.metrics import summarise

    out = {}
    for name, e in errors.items():
        part = np.asarray(e)[mask]
        out[name] = {**summarise(part), "ci95": bootstrap_intervals(part, seed=seed)}
    return out
