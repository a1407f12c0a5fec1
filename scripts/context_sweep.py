"""The object context search's weight and window against the plain best match, on one model's
clicks (``cadon-viz eval landing``'s held-out clicks) and multi-object pairs, in one pass.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/context_sweep.py --dataset /tmp/cb320 \
        --benchmark results/cb320/keypoints.json --model RUN_OR_CHECKPOINT \
        --weights 1 2 4 8 --radii 0.0175 0.0375 0.0575 --out results/context_sweep

Each target's likeness to the clicked object is computed once and every setting is read off
it, so the settings are compared on the same clicks and pairs. Clutter frames are described
at ``--clutter-scale`` times the training size. For each (weight, radius): the clicks on the
clicked category with their 95% interval over clicks, the paired difference to the plain
search, the background share, and the multi-object pairs within 0.05 with the paired
difference (intervals over query keypoints). ``--min-window`` also scores each weight with
every pixel's smallest context over the radii (radius "min"; -1 in the JSON). Writes
OUT/sweep.md and OUT/sweep.json; the last line printed is the JSON.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
import tyro
from tqdm import tqdm

from cadon_viz.data import Dataset
from cadon_viz.data.foreground import frame_above_table
from cadon_viz.data.keypoints import load_keypoints
from cadon_viz.eval.intervals import paired_differences, query_clusters
from cadon_viz.eval.landing import clicks_by_source, outcome, sample_clicks
from cadon_viz.eval.landing_rates import OUTCOMES, category_rate, paired_rate_difference
from cadon_viz.eval.methods import load_methods
from cadon_viz.eval.pairs import evaluation_pairs, pair_error
from cadon_viz.model.context import (
    ObjectContext,
    clicked_object,
    context_image,
    context_match,
    likeness_image,
)
from cadon_viz.model.scale import describe_as

PLAIN = (0.0, 0.0)
MIN_WINDOW = -1.0  # the radius of a setting whose context is the smallest over every window


def radius_label(radius: float) -> str:
    return "min" if radius == MIN_WINDOW else f"{radius:g}"


def object_set(desc: torch.Tensor, frame, settings: ObjectContext) -> torch.Tensor:
    """The frame's object descriptors above its table (all pixels with no table found)."""
    return clicked_object(desc, frame_above_table(frame), settings)


def contexts(target: torch.Tensor, objects: torch.Tensor, radii: list[float]) -> dict:
    """Radius -> context image of one target (one likeness image for all); MIN_WINDOW -> each
    pixel's smallest context over the radii."""
    like = likeness_image(target, objects)
    height, width = target.shape[1:]
    images = {r: context_image(like, ObjectContext(radius=r).radius_px(height, width))
              for r in radii}
    images[MIN_WINDOW] = np.minimum.reduce(list(images.values()))
    return images


def pick(squared: np.ndarray, images: dict, setting: tuple[float, float]) -> tuple[int, int]:
    """The match of one setting (weight 0: the plain best match)."""
    weight, radius = setting
    return context_match(squared, images[radius] if weight else squared, weight)


@torch.no_grad()
def main(dataset: Path, benchmark: Path, model: Path, weights: list[float],
         radii: list[float], out: Path = Path("results/context_sweep"),
         clutter_scale: float = 2.0, max_pairs: int = 2000, seed: int = 0,
         versus: tuple[float, float] = (ObjectContext().weight, ObjectContext().radius),
         min_window: bool = False) -> None:
    """Scores every (weight, radius); see the module docstring.

    Args:
        versus: A (weight, radius) every setting is also paired with (the default search's
            when it is among the settings).
        min_window: Also score each weight with every pixel's smallest context over the
            radii (radius "min": a wide window where the target's object is large, a narrow
            one where it is small).
    """
    ds = Dataset.open(dataset)
    methods = load_methods((model,), False, (clutter_scale,) if clutter_scale != 1 else ())
    name, method = list(methods.items())[-1]
    settings = [PLAIN] + [(w, r) for w in weights
                          for r in [*radii, *([MIN_WINDOW] if min_window else [])]]
    versus = tuple(versus) if tuple(versus) in settings else None
    base = ObjectContext()

    clicks, targets, frames = sample_clicks(ds, 4, 10, seed, 0)
    target_desc = [describe_as(method, frames[(t.scene, t.frame)].rgb()[None], True)[0].float()
                   for t in targets]
    codes = {s: np.full((len(clicks), len(targets)), -1, np.int8) for s in settings}
    by_source = clicks_by_source(clicks)
    for key, members in tqdm(by_source.items(), desc=f"{name} clicks", unit="frame"):
        source = method.describe(frames[key].rgb()[None])[0].float()
        objects = object_set(source, frames[key], base)
        for j, t in enumerate(targets):
            wanted = [i for i in members if clicks[i].clicked.category in t.shows]
            if not wanted:
                continue
            images = contexts(target_desc[j], objects, radii)
            for i in wanted:
                u, v = clicks[i].uv
                query = source[:, v, u][:, None, None]
                squared = (target_desc[j] - query).pow(2).sum(0).numpy()
                for s in settings:
                    mu, mv = pick(squared, images, s)
                    codes[s][i, j] = OUTCOMES.index(outcome(t.instance_mask[mv, mu], t.objects,
                                                            clicks[i].clicked))

    content = load_keypoints(benchmark)
    images_by_id = {i.id: i for i in content.images}

    def frame(image_id: int):
        record = images_by_id[image_id]
        return ds.scene(record.scene).frame(record.frame)

    cache: dict = {}

    def desc(image_id: int) -> torch.Tensor:
        if image_id not in cache:
            clutter = images_by_id[image_id].kind == "multi_object"
            cache[image_id] = describe_as(method, np.array(frame(image_id).rgb())[None],
                                          clutter)[0].float()
        return cache[image_id]

    pairs = evaluation_pairs(content, "multi_object", max_pairs, seed)
    errors = {s: [] for s in settings}
    sets, last = {}, None
    for pair in tqdm(pairs, desc=f"{name} pairs", unit="pair"):
        q, t = pair.query_image, pair.target_image
        if q not in sets:
            sets[q] = object_set(desc(q), frame(q), base)
        if last is None or last[0] != (q, t):
            last = ((q, t), contexts(desc(t), sets[q], radii))
        u, v = (int(round(c)) for c in pair.query_uv)
        squared = (desc(t) - desc(q)[:, v, u][:, None, None]).pow(2).sum(0).numpy()
        target = frame(t)
        for s in settings:
            errors[s].append(pair_error(pair, np.array(pick(squared, last[1], s)),
                                        target.width, target.height))

    clusters = query_clusters(pairs)
    hits = {s: ((c == 0) | (c == 1)).sum(1) for s, c in codes.items()}
    totals = (codes[PLAIN] >= 0).sum(1)
    rows = {}
    for s in settings:
        rate, low, high = category_rate(hits[s], totals, seed=seed)
        e = np.asarray(errors[s])
        rows[f"weight {s[0]:g}, radius {radius_label(s[1])}"] = {
            "weight": s[0], "radius": s[1],
            "clicks": rate, "clicks_ci95": [low, high],
            "clicks_paired": paired_rate_difference(hits[s], hits[PLAIN], totals, seed=seed),
            "background": float((codes[s] == OUTCOMES.index("background")).sum()
                                / max(totals.sum(), 1)),
            "multi_object": float((e <= 0.05).mean()),
            "multi_object_paired": paired_differences(np.asarray(errors[PLAIN]), e, seed=seed,
                                                      clusters=clusters)["under_0.05"],
        }
        if versus is not None:
            rows[f"weight {s[0]:g}, radius {radius_label(s[1])}"] |= {
                "clicks_versus": paired_rate_difference(hits[s], hits[versus], totals,
                                                        seed=seed),
                "multi_object_versus": paired_differences(
                    np.asarray(errors[versus]), e, seed=seed, clusters=clusters)["under_0.05"],
            }
    tag = "" if versus is None else f"W {versus[0]:g}, r {versus[1]:g}"
    extra = "" if versus is None else f" clicks - {tag} [95%] | multi-object - {tag} [95%] |"
    lines = [f"{name}: {int((totals > 0).sum())} clicks, {len(pairs)} multi-object pairs",
             "", "| weight | radius (of the diagonal) | clicks on the clicked category [95%] | "
             "- plain [95%] | background | multi-object < 0.05 | - plain [95%] |" + extra,
             "|---|---|---|---|---|---|---|" + ("---|---|" if versus else "")]

    def diff(d: dict) -> str:
        return f"{d['difference']:+.3f} [{d['low']:+.3f}, {d['high']:+.3f}]"

    for r in rows.values():
        lines.append(f"| {r['weight']:g} | {radius_label(r['radius'])} | {r['clicks']:.3f} "
                     f"[{r['clicks_ci95'][0]:.3f}, {r['clicks_ci95'][1]:.3f}] | "
                     f"{diff(r['clicks_paired'])} | {r['background']:.3f} | "
                     f"{r['multi_object']:.3f} | {diff(r['multi_object_paired'])} |"
                     + ("" if versus is None else f" {diff(r['clicks_versus'])} | "
                        f"{diff(r['multi_object_versus'])} |"))
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.md").write_text("\n".join(lines) + "\n")
    (out / "sweep.json").write_text(json.dumps({"model": name, "rows": rows}, indent=1) + "\n")
    print("\n".join(lines))
    print(json.dumps({"model": name, "rows": rows}))


if __name__ == "__main__":
    tyro.cli(main)
