"""Query-time consistency on a keypoint benchmark: the plain best match (the paper's figure)
against the cycle-consistent match and the descriptor-patch match, on the same pairs.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/query_consistency.py --benchmark B.json \
        --dataset DATA --models RUN1 RUN2 --out results/query

For each model and target kind: the fraction of pairs within 0.05 of the diagonal per rule,
with a 95 % bootstrap interval over query keypoints, the paired difference to the plain
best match, and the median time of one query (descriptors cached, as a click in the app).
Writes OUT/query.md and OUT/query.json; the last line printed is the JSON.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import torch
import tyro
from tqdm import tqdm

from cadon_viz.data import Dataset
from cadon_viz.data.keypoints import load_keypoints
from cadon_viz.eval.intervals import bootstrap_intervals, paired_differences, query_clusters
from cadon_viz.eval.pairs import evaluation_pairs, pair_error
from cadon_viz.model.checkpoint import model_name
from cadon_viz.model.infer import DescriptorModel
from cadon_viz.model.query import best_match, cycle_consistent_match, patch_match


def rules(k: int, radius: int, step: int) -> dict:
    """Name -> ``rule(source, uv, target) -> (u, v)``."""
    return {
        "best match": lambda s, uv, t: best_match(s[:, uv[1], uv[0]], t)[0],
        f"cycle k={k}": lambda s, uv, t: cycle_consistent_match(s, uv, t, k)[0],
        f"patch r={radius} step={step}": lambda s, uv, t: patch_match(s, uv, t, radius, step)[0],
    }


def _cached(model: DescriptorModel, frame, cache: dict[int, torch.Tensor]):
    """``describe(image_id)``: the image's descriptors, computed once into ``cache``."""

    def describe(image_id: int) -> torch.Tensor:
        if image_id not in cache:
            cache[image_id] = model.describe(np.array(frame(image_id).rgb())[None])[0].float()
        return cache[image_id]

    return describe


def main(benchmark: Path, dataset: Path, models: list[Path], out: Path = Path("results/query"),
         max_pairs: int = 1000, k: int = 8, radius: int = 1, step: int = 2,
         seed: int = 0) -> None:
    """Scores each rule on each model; see the module docstring."""
    torch.set_grad_enabled(False)
    content = load_keypoints(benchmark)
    ds = Dataset.open(dataset)
    images = {i.id: i for i in content.images}

    def frame(image_id: int):
        record = images[image_id]
        return ds.scene(record.scene).frame(record.frame)

    table: dict = {}
    for path in models:
        model = DescriptorModel.load(path)
        name = model_name(path, model.meta)
        cache: dict[int, torch.Tensor] = {}
        describe = _cached(model, frame, cache)

        for kind in ("single_object", "multi_object"):
            pairs = evaluation_pairs(content, kind, max_pairs, seed)
            if not pairs:
                continue
            errors = {r: [] for r in rules(k, radius, step)}
            seconds = {r: [] for r in errors}
            for pair in tqdm(pairs, desc=f"{name} {kind}", unit="pair"):
                source, target = describe(pair.query_image), describe(pair.target_image)
                uv = tuple(int(round(c)) for c in pair.query_uv)
                size = frame(pair.target_image)
                for rule, match in rules(k, radius, step).items():
                    t0 = time.perf_counter()
                    uv_match = match(source, uv, target)
                    seconds[rule].append(time.perf_counter() - t0)
                    errors[rule].append(pair_error(pair, np.array(uv_match), size.width,
                                                   size.height))
            clusters = query_clusters(pairs)
            plain = np.asarray(errors["best match"])
            rows = {}
            for rule, e in errors.items():
                e = np.asarray(e)
                rows[rule] = {
                    "under_0.05": float((e <= 0.05).mean()),
                    "ci95": bootstrap_intervals(e, seed=seed, clusters=clusters)["under_0.05"],
                    "paired": paired_differences(plain, e, seed=seed,
                                                 clusters=clusters)["under_0.05"],
                    "median_ms": 1000 * float(np.median(seconds[rule])),
                    "pairs": int(e.size),
                }
            table.setdefault(name, {})[kind] = rows
        cache.clear()
    out.mkdir(parents=True, exist_ok=True)
    lines = ["| model | targets | rule | within 0.05 | 95 % CI | - best match [95 % CI] | ms |",
             "|---|---|---|---|---|---|---|"]
    for name, kinds in table.items():
        for kind, rows in kinds.items():
            for rule, r in rows.items():
                d = r["paired"]
                lines.append(
                    f"| {name} | {kind} | {rule} | {r['under_0.05']:.3f} | "
                    f"[{r['ci95'][0]:.3f}, {r['ci95'][1]:.3f}] | {d['difference']:+.3f} "
                    f"[{d['low']:+.3f}, {d['high']:+.3f}] | {r['median_ms']:.1f} |")
    (out / "query.md").write_text("\n".join(lines) + "\n")
    (out / "query.json").write_text(json.dumps(table, indent=1))
    print("\n".join(lines))
    print(json.dumps(table))


if __name__ == "__main__":
    tyro.cli(main)
