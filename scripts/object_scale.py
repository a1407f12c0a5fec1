"""How large the objects look in single-object frames and in the clutter scenes.

    .venv/bin/python scripts/object_scale.py /tmp/cb320 --every 3 --out results/scale/cb320.json

For every ``--every``-th frame: in single-object sequences the object's mask, in
multi-object scenes each instance's visible pixels (instance mask), with the median depth
under them. Prints per scene kind the median visible area in pixels (10th and 90th
percentiles), the median depth in metres, and the linear scale of a clutter object against a
single object (the square root of the area ratio). Ground-truth masks are read only to
report. The last line is JSON (also written to ``--out``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def object_sizes(labels: np.ndarray, depth: np.ndarray) -> list[tuple[int, float]]:
    """``(visible pixels, median depth)`` of each label ``> 0`` in ``int (H, W)`` ``labels``,
    the depth taken over its pixels with depth ``> 0`` (``nan`` where none has)."""
    labels, depth = np.asarray(labels), np.asarray(depth, dtype=np.float64)
    out = []
    for label in np.unique(labels[labels > 0]):
        pixels = labels == label
        valid = pixels & np.isfinite(depth) & (depth > 0)
        out.append((int(pixels.sum()), float(np.median(depth[valid])) if valid.any()
                    else float("nan")))
    return out


def summarise(sizes: list[tuple[int, float]]) -> dict[str, float]:
    """Count, median and 10th/90th percentile of the areas, median depth."""
    areas = np.array([a for a, _ in sizes], dtype=np.float64)
    depths = np.array([d for _, d in sizes], dtype=np.float64)
    if not len(areas):
        return {"objects": 0}
    return {"objects": len(areas), "area_median": float(np.median(areas)),
            "area_p10": float(np.percentile(areas, 10)),
            "area_p90": float(np.percentile(areas, 90)),
            "depth_median": float(np.nanmedian(depths)) if np.isfinite(depths).any()
            else float("nan")}


def linear_scale(single: dict[str, float], clutter: dict[str, float]) -> float:
    """How large a clutter object looks against a single object, linearly: the square root
    of the ratio of their median areas."""
    return float(np.sqrt(clutter["area_median"] / single["area_median"]))


def main(argv: list[str] | None = None) -> int:
    from cadon_viz.data import Dataset
    from cadon_viz.data.files import atomic_write_text

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--every", type=int, default=3, help="take every N-th frame")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.every < 1:
        parser.error(f"--every must be >= 1, got {args.every}")
    sizes: dict[str, list[tuple[int, float]]] = {"single_object": [], "multi_object": []}
    for scene in Dataset.open(args.dataset).scenes:
        kind = scene.meta.kind
        for frame in scene.frames[::args.every]:
            labels = (frame.instance_mask() if kind == "multi_object"
                      else (np.asarray(frame.mask()) > 0).astype(np.int32))
            sizes[kind] += object_sizes(labels, frame.depth())
    rows = {kind: summarise(s) for kind, s in sizes.items()}
    result = {"dataset": str(args.dataset), "every": args.every, "kinds": rows}
    if rows["single_object"]["objects"] and rows["multi_object"]["objects"]:
        result["clutter_linear_scale"] = linear_scale(rows["single_object"],
                                                      rows["multi_object"])
    print("| frames | objects | visible area, px: median (10th-90th) | median depth, m |")
    print("|---|---|---|---|")
    for kind, r in rows.items():
        if r["objects"]:
            print(f"| {kind} | {r['objects']} | {r['area_median']:.0f} ({r['area_p10']:.0f}"
                  f"-{r['area_p90']:.0f}) | {r['depth_median']:.3f} |")
    if "clutter_linear_scale" in result:
        print(f"a clutter object looks {result['clutter_linear_scale']:.2f}x as large "
              f"(linearly) as a single object")
    line = json.dumps(result)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out, line + "\n")
    print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
