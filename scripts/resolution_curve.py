"""Quality against training wall time of checkpoints named ``VARIANT:NET-SIZE-STEP``.

Reads one ``cadon-viz eval correspondence`` metrics.json per object set (its methods named
like ``don:fpn-320-1500`` by the links of the evaluation) and each series' seconds per
training step, and plots the fraction of pairs within 0.05 of the diagonal (single- and
multi-object, with the 95% intervals) against the wall time a run took to reach each
checkpoint, so that recipes of different step costs are compared at equal time.

    python scripts/resolution_curve.py \
        --metrics cans-books=docs/results/clutter/resolution/cans-books/steps/metrics.json \
                  ycb=docs/results/clutter/resolution/ycb/steps/metrics.json \
        --seconds don:fpn-320=0.289 don-soft:fpn-320=0.456 don:dilated-160=0.220 \
        --out docs/results/clutter/resolution/curve.png

The last line printed is JSON: every point plotted.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import tyro  # noqa: E402

KINDS = (("single_object", "single-object"), ("multi_object", "multi-object (clutter)"))


@dataclass(frozen=True)
class CurveConfig:
    """Options of resolution_curve.py.

    Attributes:
        metrics: ``SET=metrics.json`` per object set.
        seconds: ``SERIES=SECONDS`` per training step of each series (``VARIANT:NET-SIZE``).
        out: The figure.
    """

    metrics: tuple[str, ...]
    seconds: tuple[str, ...]
    out: Path = Path("docs/results/clutter/resolution/curve.png")


def split_name(name: str) -> tuple[str, int] | None:
    """``"don:fpn-320-1500"`` -> ``("don:fpn-320", 1500)``; None for other names."""
    series, _, step = name.rpartition("-")
    return (series, int(step)) if series and step.isdigit() else None


def parse_pairs(items: tuple[str, ...], what: str) -> dict[str, str]:
    """``("A=B", ...)`` -> ``{"A": "B"}``, exiting with a message on a malformed item."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key or not value:
            raise SystemExit(f"ERROR bad {what} {item!r}: expected NAME=VALUE")
        out[key] = value
    return out


def points(metrics: dict, kind: str, seconds: dict[str, float]) -> dict[str, list[tuple]]:
    """``{series: [(wall seconds, step, fraction, low, high), ...]}`` sorted by step."""
    out: dict[str, list[tuple]] = {}
    for name, row in metrics[kind].items():
        split = split_name(name)
        if split is None or split[0] not in seconds:
            continue
        low, high = row["ci95"]["under_0.05"]
        out.setdefault(split[0], []).append(
            (split[1] * seconds[split[0]], split[1], row["under_0.05"], low, high))
    return {k: sorted(v, key=lambda p: p[1]) for k, v in out.items()}


def main() -> None:
    args = tyro.cli(CurveConfig, description=__doc__.splitlines()[0])
    files = parse_pairs(args.metrics, "--metrics")
    seconds = {k: float(v) for k, v in parse_pairs(args.seconds, "--seconds").items()}
    missing = [v for v in files.values() if not Path(v).is_file()]
    if missing:
        raise SystemExit(f"ERROR {missing[0]}: no such metrics.json")
    sets = {k: json.loads(Path(v).read_text()) for k, v in files.items()}
    fig, axes = plt.subplots(len(sets), 2, figsize=(11, 3.8 * len(sets)), squeeze=False)
    record: dict = {}
    colours = {name: f"C{i}" for i, name in enumerate(sorted(seconds))}  # one per series
    for row, (set_name, metrics) in enumerate(sets.items()):
        for col, (kind, title) in enumerate(KINDS):
            ax = axes[row][col]
            series = points(metrics, kind, seconds)
            record.setdefault(set_name, {})[kind] = series
            for name, pts in sorted(series.items()):
                x = [p[0] / 60 for p in pts]
                y = [p[2] for p in pts]
                err = [[p[2] - p[3] for p in pts], [p[4] - p[2] for p in pts]]
                ax.errorbar(x, y, yerr=err, marker="o", capsize=3, label=name,
                            color=colours[name])
            ax.set_title(f"{set_name}, {title}: pairs within 0.05")
            ax.set_xlabel("training wall time (minutes, two runs side by side on 2 cores)")
            ax.grid(alpha=0.3)
        axes[row][0].legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")
    print(json.dumps(record))


if __name__ == "__main__":
    main()
