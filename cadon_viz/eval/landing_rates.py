"""Landing outcomes as numbers: the shares, rates and paired differences of where matches
landed, their table and plot. No torch: :mod:`cadon_viz.eval.pair_runs` pairs saved outcome
files with it alone, without loading a network.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

OUTCOMES = ("same_instance", "same_category", "other_category", "distractor", "background")
"""Where a match can land: on the clicked instance, on another instance of its category, on
an object of another category, on a distractor, or on no object."""


def category_rate(hits: np.ndarray, totals: np.ndarray, n_boot: int = 2000,
                  seed: int = 0) -> tuple[float, float, float]:
    """Pooled rate ``sum(hits) / sum(totals)`` with a 95% bootstrap interval over clicks.

    Each click contributes ``hits[i]`` of its ``totals[i]`` matches; clicks are resampled
    whole, since the matches of one click are not independent.

    Returns:
        ``(rate, low, high)``; NaNs for no matches.
    """
    hits, totals = np.asarray(hits, np.float64), np.asarray(totals, np.float64)
    if totals.sum() == 0:
        return float("nan"), float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(totals), (n_boot, len(totals)))
    boot = hits[idx].sum(1) / np.maximum(totals[idx].sum(1), 1e-12)
    return (float(hits.sum() / totals.sum()), float(np.percentile(boot, 2.5)),
            float(np.percentile(boot, 97.5)))


def paired_rate_difference(hits_a: np.ndarray, hits_b: np.ndarray, totals: np.ndarray,
                           n_boot: int = 2000, seed: int = 0) -> dict[str, float]:
    """Rate of ``a`` minus rate of ``b`` on the same clicks, with a 95% interval from
    resampling the clicks (the same resamples for both)."""
    a, b = np.asarray(hits_a, np.float64), np.asarray(hits_b, np.float64)
    totals = np.asarray(totals, np.float64)
    if totals.sum() == 0:
        return {"difference": float("nan"), "low": float("nan"), "high": float("nan")}
    idx = np.random.default_rng(seed).integers(0, len(totals), (n_boot, len(totals)))
    boot = (a[idx].sum(1) - b[idx].sum(1)) / np.maximum(totals[idx].sum(1), 1e-12)
    return {"difference": float((a.sum() - b.sum()) / totals.sum()),
            "low": float(np.percentile(boot, 2.5)), "high": float(np.percentile(boot, 97.5))}


@dataclass(frozen=True)
class LandingResult:
    """Where one model's matches landed.

    Attributes:
        model: The model's name.
        outcomes: ``(clicks, targets)`` index into :data:`OUTCOMES`; -1 where the target
            does not show the clicked category (not scored).
        masked_outcomes: The same for the best match searched over the target's object
            pixels only (None if not searched).
        foreground_outcomes: The same for the search over the pixels standing above the
            support plane of the target's depth (:mod:`cadon_viz.data.foreground`; no
            ground truth), or None.
    """

    model: str
    outcomes: np.ndarray
    masked_outcomes: np.ndarray | None = None
    foreground_outcomes: np.ndarray | None = None

    def subset(self, clicks: np.ndarray, pairs: np.ndarray | None = None,
               masked: bool = False, foreground: bool = False) -> LandingResult:
        """The result on some clicks (and pairs) only, of one search.

        Args:
            clicks: ``bool (clicks,)``: the clicks kept (rows).
            pairs: Optional ``bool (clicks, targets)``: matches outside it are not scored.
            masked: Take the object-pixel search's outcomes.
            foreground: Take the depth-foreground search's outcomes.
        """
        source = (self.foreground_outcomes if foreground else
                  self.masked_outcomes if masked else self.outcomes)
        if source is None:
            kind = "depth-foreground" if foreground else "object-pixel"
            raise ValueError(f"{self.model}: no {kind} search was run")
        out = source.copy()
        if pairs is not None:
            out[~np.asarray(pairs, dtype=bool)] = -1
        return LandingResult(self.model, out[np.asarray(clicks, dtype=bool)])

    @property
    def totals(self) -> np.ndarray:
        """``(clicks,)`` scored matches of each click."""
        return (self.outcomes >= 0).sum(1)

    @property
    def hits(self) -> np.ndarray:
        """``(clicks,)`` matches of each click that landed on the clicked category."""
        return ((self.outcomes == 0) | (self.outcomes == 1)).sum(1)

    @property
    def rate(self) -> float:
        """Share of the scored matches that landed on the clicked category (NaN for none):
        the category rate of :meth:`summary`, without its interval."""
        total = self.totals.sum()
        return float(self.hits.sum() / total) if total else float("nan")

    def summary(self, seed: int = 0) -> dict[str, object]:
        """Share of each outcome, and the category rate (same instance or same category)
        with its 95% interval over clicks."""
        totals = self.totals
        shares = {name: float((self.outcomes == i).sum() / max(totals.sum(), 1))
                  for i, name in enumerate(OUTCOMES)}
        rate, low, high = category_rate(self.hits, totals, seed=seed)
        return {"matches": int(totals.sum()), "clicks": int((totals > 0).sum()),
                "category": rate, "category_ci95": [low, high], **shares}


def paired_table(results: Sequence[LandingResult], reference: str,
                 seed: int = 0) -> dict[str, dict[str, float]]:
    """``{"a - reference": difference}`` of the category rate for every other model."""
    ref = next((r for r in results if r.model == reference), None)
    if ref is None:
        return {}
    return {f"{r.model} - {reference}": paired_rate_difference(r.hits, ref.hits, ref.totals,
                                                               seed=seed)
            for r in results if r is not ref}


def markdown_table(summaries: Mapping[str, Mapping[str, object]],
                   paired: Mapping[str, Mapping[str, float]] | None = None) -> str:
    """One row per model: category rate with its interval, then each outcome's share; then
    the paired differences of the category rate, if any."""
    head = ("| model | matches | on the clicked category [95%] | same instance | "
            "other instance | other category | distractor | background |")
    lines = [head, "|---|---|---|---|---|---|---|---|"]
    for name, s in summaries.items():
        low, high = s["category_ci95"]
        lines.append(f"| {name} | {s['matches']} | {s['category']:.3f} [{low:.3f}, {high:.3f}]"
                     + "".join(f" | {s[k]:.3f}" for k in OUTCOMES) + " |")
    if paired:
        lines += ["", "| on the clicked category, paired (same clicks) | difference [95%] |",
                  "|---|---|"]
        lines += [f"| {label} | {d['difference']:+.3f} [{d['low']:+.3f}, {d['high']:+.3f}] |"
                  for label, d in paired.items()]
    return "\n".join(lines)


def plot_landing(summaries: Mapping[str, Mapping[str, object]], out) -> None:
    """Stacked bars, one per model, of where its matches landed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = ("#1a9850", "#91cf60", "#d73027", "#fdae61", "#bdbdbd")
    names = list(summaries)
    fig, ax = plt.subplots(figsize=(7, 0.6 * len(names) + 1.4))
    left = np.zeros(len(names))
    for key, colour in zip(OUTCOMES, colours, strict=True):
        share = np.array([float(summaries[n][key]) for n in names])
        ax.barh(names, share, left=left, color=colour, label=key.replace("_", " "))
        left += share
    ax.set_xlim(0, 1)
    ax.set_xlabel("share of best matches in clutter frames")
    ax.invert_yaxis()
    ax.legend(ncol=3, fontsize=8, loc="upper center",
              bbox_to_anchor=(0.5, -0.25 - 0.1 / len(names)))
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
