"""The clutter diagnosis of ``cadon-viz eval landing``, split four ways.

Each split is the landing table of :mod:`cadon_viz.eval.landing` on part of the clicks or of
the matches, with the same bootstrap over clicks and paired differences to the reference:

* by the clicked instance: ``held_out_instance`` (no training sequence shows it) and
  ``training_instance`` (clicks of every source, the training-sequence clicks included);
* by the clicked category (held-out clicks): ``category_NAME``;
* by the clicked category's visible pixel area in the clutter frame (all its instances
  there), in three bins at the terciles of the held-out clicks' scored matches:
  ``area_small``, ``area_medium``, ``area_large``;
* by the search region: ``object_pixels`` (and per instance split), the best match searched
  only over the clutter frame's object pixels (DON's "masked" figure): what is left of the
  background share moves to objects, so wrong-object errors show apart from background ones;
  and ``depth_foreground``, the search over the pixels standing above the support plane of
  the clutter frame's depth (:mod:`cadon_viz.data.foreground`): the same idea without ground
  truth, as a robot can run it.

Ground truth is used to report only.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from cadon_viz.data.scene import Dataset
from cadon_viz.eval.landing import Click, Target, main_object
from cadon_viz.eval.landing_rates import OUTCOMES, LandingResult, markdown_table, paired_table

SPLITS: dict[str, str] = {
    "held_out_instance": "clicked instance held out of training",
    "training_instance": "clicked instance seen in training",
    "area_small": "clicked category's area in the clutter frame: small",
    "area_medium": "clicked category's area in the clutter frame: medium",
    "area_large": "clicked category's area in the clutter frame: large",
    "object_pixels": "search over object pixels only",
    "object_pixels_held_out_instance": "object pixels only, held-out instance",
    "object_pixels_training_instance": "object pixels only, training instance",
    "depth_foreground": "search over pixels above the table plane (from depth, no labels)",
}
"""Key in ``landing.json["splits"]`` -> what the row holds; besides these, one
``category_NAME`` row per clicked category (:func:`category_splits`)."""

CATEGORY_PREFIX = "category_"


def split_label(key: str) -> str:
    """What the split ``key`` holds, in words."""
    if key in SPLITS:
        return SPLITS[key]
    return f"clicked category: {key.removeprefix(CATEGORY_PREFIX)}"


def category_splits(results: Sequence[LandingResult], clicks: Sequence[Click], reference: str,
                    seed: int = 0) -> dict[str, dict[str, object]]:
    """``{"category_NAME": row}``: the held-out clicks on each clicked category apart, so a
    category whose held-out instance looks unlike its training instances shows by itself."""
    base = ~np.array([c.training for c in clicks], dtype=bool)
    names = np.array([str(c.clicked.category) for c in clicks])
    return {f"{CATEGORY_PREFIX}{name}": _row(results, reference, seed, base & (names == name))
            for name in sorted(set(names[base]))}


def training_objects(dataset: Dataset) -> frozenset[str]:
    """Instance names (``ObjectInfo.object``) of the training single-object sequences."""
    return frozenset(o.object for s in dataset.by_kind("single_object")
                     if s.meta.split == "train" and (o := main_object(s)) is not None
                     and o.object is not None)


def main_rows(results: Sequence[LandingResult], clicks: Sequence[Click], reference: str,
              seed: int = 0) -> tuple[dict[str, dict], dict[str, dict[str, float]]]:
    """The main landing rows (summaries and paired differences) over the held-out clicks
    only, the clicks on training sequences left out: the figures as before those clicks."""
    held = [r.subset(~np.array([c.training for c in clicks], dtype=bool)) for r in results]
    return {r.model: r.summary(seed) for r in held}, paired_table(held, reference, seed)


def category_areas(clicks: Sequence[Click], targets: Sequence[Target]) -> np.ndarray:
    """``int64 (clicks, targets)`` pixels of the clicked category's objects in each target."""
    per_target = []
    for t in targets:
        ids, counts = np.unique(np.asarray(t.instance_mask), return_counts=True)
        area: dict[str, int] = {}
        for i, n in zip(ids.tolist(), counts.tolist(), strict=True):
            o = t.objects.get(int(i))
            if o is not None and o.category and not o.distractor:
                area[o.category] = area.get(o.category, 0) + int(n)
        per_target.append(area)
    return np.array([[a.get(c.clicked.category, 0) for a in per_target] for c in clicks],
                    dtype=np.int64).reshape(len(clicks), len(targets))


def tercile_bins(areas: np.ndarray, scored: np.ndarray
                 ) -> tuple[tuple[float, float], dict[str, np.ndarray]]:
    """Tercile edges of the scored matches' areas and the ``bool`` mask of each bin.

    Args:
        areas: ``(clicks, targets)`` areas (:func:`category_areas`).
        scored: ``bool (clicks, targets)``: the matches the edges are taken over (the bins
            cover every match).

    Returns:
        ``((low, high), {"area_small": a <= low, "area_medium": low < a <= high,
        "area_large": a > high})``; NaN edges and empty bins without scored matches.
    """
    values = np.asarray(areas, dtype=np.float64)[np.asarray(scored, dtype=bool)]
    if values.size == 0:
        empty = np.zeros(np.shape(areas), dtype=bool)
        return (float("nan"), float("nan")), {k: empty for k in SPLITS if k.startswith("area")}
    low, high = (float(q) for q in np.quantile(values, [1 / 3, 2 / 3]))
    return (low, high), {"area_small": areas <= low,
                         "area_medium": (areas > low) & (areas <= high),
                         "area_large": areas > high}


def held_out_instances(clicks: Sequence[Click], trained: frozenset[str]) -> np.ndarray:
    """``bool (clicks,)``: the clicked instance is shown by no training sequence."""
    return np.array([c.clicked.object not in trained for c in clicks], dtype=bool)


def _row(results: Sequence[LandingResult], reference: str, seed: int, clicks: np.ndarray,
         pairs: np.ndarray | None = None, masked: bool = False,
         foreground: bool = False) -> dict[str, object]:
    parts = [r.subset(clicks, pairs, masked, foreground) for r in results]
    return {"clicks": int(np.asarray(clicks).sum()),
            "models": {p.model: p.summary(seed) for p in parts},
            "paired": paired_table(parts, reference, seed)}


def landing_splits(results: Sequence[LandingResult], clicks: Sequence[Click],
                   targets: Sequence[Target], trained: frozenset[str], reference: str,
                   seed: int = 0) -> dict[str, object]:
    """Every split of :data:`SPLITS` (what goes into ``landing.json``, beside the main rows).

    Args:
        results: One :class:`LandingResult` per model, on ``clicks`` x ``targets``.
        clicks, targets: As :func:`cadon_viz.eval.landing.sample_clicks` returns them.
        trained: Instance names of the training sequences
            (:func:`training_objects`).
        reference: Model name of the paired differences.
        seed: Seed of the bootstrap.

    Returns:
        ``{"splits": {key: {"clicks", "models", "paired"[, "area_px"]}},
        "area_terciles_px": [low, high], "clicks": {"held_out_sequences",
        "training_sequences"}}``.
    """
    base = ~np.array([c.training for c in clicks], dtype=bool)
    held = held_out_instances(clicks, trained)
    areas = category_areas(clicks, targets)
    scored = results[0].outcomes >= 0 if results else np.zeros(areas.shape, dtype=bool)
    (low, high), bins = tercile_bins(areas, scored & base[:, None])
    splits: dict[str, dict] = {
        "held_out_instance": _row(results, reference, seed, held),
        "training_instance": _row(results, reference, seed, ~held),
        **category_splits(results, clicks, reference, seed),
    }
    ranges = {"area_small": [0.0, low], "area_medium": [low, high],
              "area_large": [high, float(areas.max()) if areas.size else float("nan")]}
    for key, mask in bins.items():
        splits[key] = {**_row(results, reference, seed, base, mask), "area_px": ranges[key]}
    masked = all(r.masked_outcomes is not None for r in results)
    if masked:
        splits["object_pixels"] = _row(results, reference, seed, base, masked=True)
        splits["object_pixels_held_out_instance"] = _row(results, reference, seed, held,
                                                         masked=True)
        splits["object_pixels_training_instance"] = _row(results, reference, seed, ~held,
                                                         masked=True)
    if results and all(r.foreground_outcomes is not None for r in results):
        splits["depth_foreground"] = _row(results, reference, seed, base, foreground=True)
    return {"splits": splits, "area_terciles_px": [low, high],
            "clicks": {"held_out_sequences": int(base.sum()),
                       "training_sequences": int((~base).sum())}}


def landing_report(results: Sequence[LandingResult], clicks: Sequence[Click],
                   targets: Sequence[Target], trained: frozenset[str], reference: str,
                   variants: Sequence[tuple[str, str]], seed: int = 0
                   ) -> tuple[dict[str, object], str]:
    """What ``eval landing`` writes: ``landing.json``'s content and ``landing.md``'s text.

    The main rows are the held-out clicks, paired with ``reference`` and each
    ``(variant, base)`` of ``variants`` with its base model (a clutter scale or the object
    context against the model without it); then every split (:func:`landing_splits`).
    """
    summaries, paired = main_rows(results, clicks, reference, seed)
    by_name = {r.model: r for r in results}
    for variant, base in variants:
        if base != reference:
            paired |= main_rows([by_name[base], by_name[variant]], clicks, base, seed)[1]
    splits = landing_splits(results, clicks, targets, trained, reference, seed)
    text = markdown_table(summaries, paired) + "\n\n" + split_table(splits)
    return {"models": summaries, "paired": paired, **splits}, text


def split_rows(splits: Mapping[str, Mapping]) -> tuple[list[str], list[str]]:
    """Markdown rows of splits (``{key: {"models", "paired"[, "area_px"]}}``): one per split
    and model with matches, and one per paired difference (NaNs left out)."""
    lines: list[str] = []
    paired_lines = []
    for key, row in splits.items():
        label = split_label(key) + (f" ({row['area_px'][0]:.0f}-{row['area_px'][1]:.0f} px)"
                               if "area_px" in row else "")
        for name, s in row["models"].items():
            if not s["matches"]:
                continue
            lo, hi = s["category_ci95"]
            lines.append(f"| {label} | {name} | {s['clicks']} | {s['matches']} | "
                         f"{s['category']:.3f} [{lo:.3f}, {hi:.3f}]"
                         + "".join(f" | {s[k]:.3f}" for k in OUTCOMES) + " |")
        paired_lines += [f"| {label} | {pair} | {d['difference']:+.3f} [{d['low']:+.3f}, "
                         f"{d['high']:+.3f}] |" for pair, d in row["paired"].items()
                         if d["difference"] == d["difference"]]
    return lines, paired_lines


def split_table(data: Mapping[str, object]) -> str:
    """Markdown of :func:`landing_splits`: one row per split and model, then the paired
    differences of the category rate per split."""
    low, high = data["area_terciles_px"]
    n = data["clicks"]
    lines = [f"**Splits** ({n['held_out_sequences']} held-out clicks, "
             f"{n['training_sequences']} clicks on training sequences; area bins at the "
             f"terciles {low:.0f} and {high:.0f} px of the clicked category's visible area in "
             "the clutter frame, over the held-out clicks' matches; 95% intervals over clicks)",
             "", "| split | model | clicks | matches | on the clicked category [95%] | "
             "same instance | other instance | other category | distractor | background |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    rows, paired_lines = split_rows(data["splits"])
    lines += rows
    if paired_lines:
        lines += ["", "| split | on the clicked category, paired (same clicks) | "
                  "difference [95%] |", "|---|---|---|", *paired_lines]
    return "\n".join(lines)
