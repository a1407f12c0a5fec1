"""How each model spreads its descriptors: within one object, and between the categories.

    .venv/bin/python scripts/descriptor_spread.py /tmp/cb --models runs/cb/don runs/cb/don-soft

On the test split's single-object frames (held-out instances; ``--frames`` per sequence),
for true matches between two frames of one sequence (pixels whose canonical object
coordinates agree within 2 mm: ``match``), random pixel pairs on one object at least 5 px
apart (``within``) and random pairs of object pixels in two frames of different categories
(``across``): the mean descriptor distance, and for the non-matches the share of pairs
closer than the margin (0.5), i.e. pairs the non-match hinge would still push. Also the
mean descriptor norm on object pixels. Ground truth
(categories, masks) is used to report only. The last stdout line is JSON.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from cadon_viz.data import Dataset
from cadon_viz.model.infer import DescriptorModel

MARGIN = 0.5


def _object_pixels(frame) -> np.ndarray:
    v, u = np.nonzero(frame.mask())
    return np.stack([u, v], axis=1)


def _matches(frame_a, frame_b, rng, n: int, tolerance_m: float = 0.002):
    """Up to ``n`` pixel pairs (A, B) whose canonical object coordinates agree."""
    from scipy.spatial import cKDTree

    ca, cb = frame_a.canonical(), frame_b.canonical()
    uv_a, uv_b = _object_pixels(frame_a), _object_pixels(frame_b)
    if ca is None or cb is None or len(uv_a) == 0 or len(uv_b) == 0:
        return None
    uv_a = uv_a[rng.integers(len(uv_a), size=n)]
    dist, index = cKDTree(cb[uv_b[:, 1], uv_b[:, 0]]).query(ca[uv_a[:, 1], uv_a[:, 0]])
    keep = dist < tolerance_m
    return uv_a[keep], uv_b[index[keep]]


def spread(model: DescriptorModel, frames: list, rng: np.random.Generator,
           pairs: int = 2000) -> dict[str, float]:
    described = []
    for frame, category in frames:
        d = model.describe(np.array(frame.rgb())[None])[0].float().cpu().numpy()
        uv = _object_pixels(frame)
        if len(uv) >= 2:
            described.append((d, uv, category, frame))
    within, across, norms, match = [], [], [], []
    for (d, _, _, fa), (d2, _, _, fb) in zip(described, described[1:], strict=False):
        if fa.scene_dir != fb.scene_dir:
            continue
        found = _matches(fa, fb, rng, pairs)
        if found is not None and len(found[0]):
            a, b = found
            match.append(np.linalg.norm(d[:, a[:, 1], a[:, 0]] - d2[:, b[:, 1], b[:, 0]], axis=0))
    for d, uv, _, _ in described:
        i, j = rng.integers(len(uv), size=(2, pairs))
        keep = np.linalg.norm(uv[i] - uv[j], axis=1) >= 5
        a, b = d[:, uv[i][keep, 1], uv[i][keep, 0]], d[:, uv[j][keep, 1], uv[j][keep, 0]]
        within.append(np.linalg.norm(a - b, axis=0))
        norms.append(np.linalg.norm(d[:, uv[:, 1], uv[:, 0]], axis=0))
    for k, (d, uv, cat, _) in enumerate(described):
        for d2, uv2, cat2, _ in described[k + 1:]:
            if cat2 == cat:
                continue
            i, j = rng.integers(len(uv), size=pairs // 4), rng.integers(len(uv2), size=pairs // 4)
            across.append(np.linalg.norm(d[:, uv[i, 1], uv[i, 0]] - d2[:, uv2[j, 1], uv2[j, 0]],
                                         axis=0))
    w, x, n = np.concatenate(within), np.concatenate(across), np.concatenate(norms)
    m = np.concatenate(match) if match else np.full(1, np.nan)
    return {"match_mean": float(m.mean()), "within_over_match": float(w.mean() / m.mean()),
            "within_mean": float(w.mean()), "within_under_margin": float((w < MARGIN).mean()),
            "across_mean": float(x.mean()), "across_under_margin": float((x < MARGIN).mean()),
            "norm_mean": float(n.mean()), "across_over_within": float(x.mean() / w.mean())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--models", type=Path, nargs="+", required=True)
    parser.add_argument("--frames", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    dataset = Dataset.open(args.dataset)
    tests = [s for s in dataset.by_kind("single_object") if s.meta.split == "test"]
    frames = []
    for scene in tests:
        picks = np.linspace(0, len(scene) - 1, args.frames).round().astype(int)
        frames += [(scene.frame(int(i)), scene.meta.objects[0].category) for i in picks]
    table = {}
    print("| model | match: mean | within: mean | within < M | within / match | across: mean "
          "| across < M | across / within | norm |\n|---|---|---|---|---|---|---|---|---|")
    for path in args.models:
        s = spread(DescriptorModel.load(path, "cpu"), frames, np.random.default_rng(args.seed))
        table[str(path)] = s
        print(f"| {path} | {s['match_mean']:.3f} | {s['within_mean']:.3f} | "
              f"{s['within_under_margin']:.3f} | {s['within_over_match']:.2f} | "
              f"{s['across_mean']:.3f} | {s['across_under_margin']:.3f} | "
              f"{s['across_over_within']:.2f} | {s['norm_mean']:.3f} |")
    print(json.dumps(table))


if __name__ == "__main__":
    main()
