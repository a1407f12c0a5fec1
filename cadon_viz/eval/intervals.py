"""Noise of the correspondence figures: bootstrap intervals over keypoint pairs, paired
differences between methods on the same pairs, and the spread over training seeds.

* :func:`bootstrap_intervals`: the percentile bootstrap of the fraction under 0.05, the median
  error and the AUC. Pairs that share a query keypoint are not independent (one query is
  matched into many targets), so the evaluation resamples whole query keypoints (a cluster
  bootstrap, ``clusters=query_clusters(pairs)``).
* :func:`paired_differences`: ``B - A`` on the same pairs, resampled together, so the
  interval holds only the noise of the pair sample, not the difference between two samples.
* :func:`seed_spread`: mean, standard deviation, minimum and maximum over runs;
  :func:`seed_t_interval`: a t-interval of their mean.

:func:`percentile_intervals` and :func:`paired_percentiles` are the two bootstraps under
them, for any weighted statistics (DON's measures use them with a mean and a median, in
:mod:`cadon_viz.eval.measure_stats`). Every function is pure and seeded.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from cadon_viz.eval.metrics import AUC_MAX, summarise

Statistic = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _under(t: float) -> Statistic:
    return lambda e, w: (w * (e <= t)).sum(-1) / w.sum(-1)


def weighted_median(e: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Weighted (lower) median of ``e`` under each row of weights ``w``."""
    order = np.argsort(e, kind="stable")
    cum = np.cumsum(w[..., order], axis=-1)
    first = (cum >= cum[..., -1:] / 2).argmax(-1)
    return e[order][first]


def _auc(e: np.ndarray, w: np.ndarray) -> np.ndarray:
    return (w * np.clip(1.0 - e / AUC_MAX, 0.0, 1.0)).sum(-1) / w.sum(-1)


STATISTICS: dict[str, Statistic] = {
    "under_0.05": _under(0.05),
    "median": weighted_median,
    f"auc_{AUC_MAX:.2f}": _auc,
}
"""Name (as in :func:`cadon_viz.eval.metrics.summarise`) -> weighted statistic
``(errors (P,), weights (..., P)) -> (...)``."""


def _weights(n: int, clusters: np.ndarray | None, n_boot: int, seed: int) -> np.ndarray:
    """``(n_boot, n)`` resampling weights: how often each pair's cluster was drawn.

    Clusters (e.g. the query keypoint of each pair) are resampled with replacement, every
    pair going with its cluster; without clusters every pair is its own cluster.
    """
    ids = np.arange(n) if clusters is None else np.unique(clusters, return_inverse=True)[1]
    k = int(ids.max()) + 1
    rng = np.random.default_rng(seed)
    counts = np.stack([np.bincount(rng.integers(0, k, k), minlength=k) for _ in range(n_boot)])
    return counts[:, ids].astype(np.float64)


def percentile_intervals(values: np.ndarray, statistics: Mapping[str, Statistic], tail: float,
                         n_boot: int, seed: int, clusters: np.ndarray | None
                         ) -> dict[str, list[float]]:
    """``{statistic: [low, high]}``: the ``tail`` and ``100 - tail`` percentiles of each
    statistic over the bootstrap resamples of ``values``.

    Args:
        values: ``(P,)`` float64 values, at least one.
        statistics: Name -> weighted statistic (as in :data:`STATISTICS`).
        tail: Percent of the resamples left out on each side.
        n_boot: Bootstrap resamples.
        seed: Seed of the resampling.
        clusters: Optional ``(P,)`` cluster of each value, resampled whole.
    """
    w = _weights(values.size, clusters, n_boot, seed)
    return {name: [float(np.percentile(v, tail)), float(np.percentile(v, 100 - tail))]
            for name, v in ((name, stat(values, w)) for name, stat in statistics.items())}


def paired_percentiles(a: np.ndarray, b: np.ndarray, statistics: Mapping[str, Statistic],
                       points: Mapping[str, float], tail: float, n_boot: int, seed: int,
                       clusters: np.ndarray | None) -> dict[str, dict[str, float]]:
    """``{statistic: {"difference", "low", "high"}}`` of ``B - A``: the point difference
    given in ``points`` and the percentiles of the differences on the same resamples.

    Args:
        a: ``(P,)`` float64 values of method A, at least one.
        b: ``(P,)`` float64 values of method B on the same pairs.
        statistics: Name -> weighted statistic (as in :data:`STATISTICS`).
        points: Name -> the reported difference of that statistic.
        tail: Percent of the resamples left out on each side.
        n_boot: Bootstrap resamples.
        seed: Seed of the resampling.
        clusters: Optional ``(P,)`` cluster of each pair, resampled whole.
    """
    w = _weights(a.size, clusters, n_boot, seed)
    out = {}
    for name, stat in statistics.items():
        diffs = stat(b, w) - stat(a, w)
        out[name] = {"difference": float(points[name]),
                     "low": float(np.percentile(diffs, tail)),
                     "high": float(np.percentile(diffs, 100 - tail))}
    return out


def same_pairs(values_a: np.ndarray, values_b: np.ndarray, what: str
               ) -> tuple[np.ndarray, np.ndarray]:
    """Both as float64 arrays.

    Raises:
        ValueError: naming ``what`` when they do not hold the same number of pairs.
    """
    a = np.asarray(values_a, dtype=np.float64)
    b = np.asarray(values_b, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"paired {what} need the same pairs, got {a.shape} and {b.shape}")
    return a, b


def bootstrap_intervals(errors: np.ndarray, n_boot: int = 2000, level: float = 0.95,
                        seed: int = 0, clusters: np.ndarray | None = None
                        ) -> dict[str, list[float]]:
    """``{statistic: [low, high]}`` percentile intervals; NaN bounds for no errors.

    Args:
        errors: ``(P,)`` errors, one per pair.
        n_boot: Bootstrap resamples.
        level: Coverage of the interval.
        seed: Seed of the resampling.
        clusters: Optional ``(P,)`` cluster of each pair (pairs sharing a query keypoint are
            not independent): whole clusters are resampled.
    """
    e = np.asarray(errors, dtype=np.float64)
    if e.size == 0:
        return {name: [float("nan"), float("nan")] for name in STATISTICS}
    return percentile_intervals(e, STATISTICS, 100 * (1 - level) / 2, n_boot, seed, clusters)


def paired_differences(errors_a: np.ndarray, errors_b: np.ndarray, n_boot: int = 2000,
                       level: float = 0.95, seed: int = 0, clusters: np.ndarray | None = None
                       ) -> dict[str, dict[str, float]]:
    """``{statistic: {"difference", "low", "high"}}`` of ``B - A`` on the same pairs
    (and the same resamples; ``clusters`` as in :func:`bootstrap_intervals`).

    Raises:
        ValueError: if the two methods were not scored on the same number of pairs.
    """
    a, b = same_pairs(errors_a, errors_b, "errors")
    if a.size == 0:
        return {name: {"difference": float("nan"), "low": float("nan"), "high": float("nan")}
                for name in STATISTICS}
    point_a, point_b = summarise(a), summarise(b)  # the figures the metrics report
    points = {name: point_b[name] - point_a[name] for name in STATISTICS}
    return paired_percentiles(a, b, STATISTICS, points, 100 * (1 - level) / 2, n_boot, seed,
                              clusters)


def seed_spread(values: Sequence[float]) -> dict[str, float]:
    """Mean, standard deviation (ddof 1; 0 for one run), min, max and count of runs."""
    v = np.asarray(values, dtype=np.float64)
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
            "min": float(v.min()), "max": float(v.max()), "runs": int(v.size)}


def seed_t_interval(values: Sequence[float], level: float = 0.95) -> tuple[float, float] | None:
    """Student-t interval of the mean over runs (None for fewer than two runs)."""
    from scipy import stats

    v = np.asarray(values, dtype=np.float64)
    if v.size < 2:
        return None
    half = stats.t.ppf(0.5 + level / 2, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size)
    return float(v.mean() - half), float(v.mean() + half)


def paired_table(errors: Mapping[str, np.ndarray], reference: str, n_boot: int = 2000,
                 seed: int = 0, clusters: np.ndarray | None = None
                 ) -> dict[str, dict[str, dict[str, float]]]:
    """``{"M - reference": paired_differences(reference, M)}`` for every other method."""
    if reference not in errors:
        return {}
    return {f"{name} - {reference}": paired_differences(errors[reference], e, n_boot, seed=seed,
                                                        clusters=clusters)
            for name, e in errors.items() if name != reference}


def kind_metrics(errors: Mapping[str, np.ndarray], metrics: Mapping[str, dict],
                 seed: int = 0, clusters: np.ndarray | None = None) -> dict[str, dict]:
    """Each method's metrics with ``ci95`` bootstrap intervals added (a new dict)."""
    return {name: {**metrics[name], "ci95": bootstrap_intervals(errors[name], seed=seed,
                                                                clusters=clusters)}
            for name in metrics}


def split_metrics(errors: Mapping[str, np.ndarray], mask: np.ndarray, seed: int = 0,
                  clusters: np.ndarray | None = None) -> dict[str, dict]:
    """Summary figures and intervals of every method on the pairs where ``mask`` holds."""
    part_clusters = None if clusters is None else np.asarray(clusters)[mask]
    out = {}
    for name, e in errors.items():
        part = np.asarray(e)[mask]
        out[name] = {**summarise(part),
                     "ci95": bootstrap_intervals(part, seed=seed, clusters=part_clusters)}
    return out


def query_clusters(pairs) -> np.ndarray:
    """``(P,)`` integer id of each pair's query keypoint (its image and position)."""
    table: dict[tuple, int] = {}
    return np.array([table.setdefault((p.query_image, *p.query_uv), len(table)) for p in pairs],
                    dtype=np.int64)
