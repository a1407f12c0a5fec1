"""Clutter and single-object figures against training steps, from committed evaluations.

    .venv/bin/python scripts/scale_steps_curve.py --out docs/results/clutter/scale/steps \
        --curves dilated-160 --runs cans-books:0=docs/results/clutter/scale/cans-books/seed0 ...

Each ``SET:SEED=FOLDER`` is one evaluation's folder (``FOLDER/correspondence/metrics.json``,
written by ``cadon-viz eval correspondence``) or a folder of them, searched for
``*/correspondence/metrics.json``; a run named again adds its folder's figures. Every
method named ``VARIANT:NET-SIZE-STEPS`` (for example ``don-soft:dilated-160-4000``) or the
same with ``@clutterK`` is a point of the curve of ``VARIANT:NET-SIZE`` (``@clutterK``) at
``STEPS``. A method evaluated in several folders of one run is scored on the same pairs
there, so the first figure found is kept.
Writes ``OUT/curve.md`` (a table per set: the fraction of multi-object pairs under 0.05 and
the single-object fraction per seed, with the mean over seeds), ``OUT/curve.png`` (both
fractions against steps, a line per seed) and ``OUT/curve.json``. The last stdout line is JSON.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import numpy as np

METHOD = re.compile(r"^(?P<curve>[\w-]+:[a-z]+-\d+)-(?P<steps>\d+)(?P<scale>@clutter[\d.]+)?$")
KINDS = ("multi_object", "single_object")


def parse_run(text: str) -> tuple[str, int, Path]:
    """``SET:SEED=FOLDER`` as ``(set, seed, folder)``."""
    try:
        key, folder = text.split("=", 1)
        name, seed = key.rsplit(":", 1)
        return name, int(seed), Path(folder)
    except ValueError:
        raise SystemExit(f"--runs {text!r}: expected SET:SEED=FOLDER") from None


def points(metrics: dict) -> dict[tuple[str, int], dict[str, float]]:
    """``{(curve name, steps): {kind: fraction under 0.05}}`` of one metrics.json's methods
    that name their steps (the curve name keeps ``@clutterK``)."""
    out: dict[tuple[str, int], dict[str, float]] = {}
    for kind in KINDS:
        for name, figures in metrics.get(kind, {}).items():
            match = METHOD.match(name)
            if match and isinstance(figures, dict) and "under_0.05" in figures:
                curve = match["curve"] + (match["scale"] or "")
                out.setdefault((curve, int(match["steps"])), {})[kind] = figures["under_0.05"]
    return out


def collect(runs: list[tuple[str, int, Path]], keep: str = "") -> dict:
    """``{set: {curve: {steps: {seed: {kind: value}}}}}`` over every run's folders, of the
    curves whose name ``keep`` (a regular expression) finds."""
    table: dict = {}
    for name, seed, folder in runs:
        one = folder / "correspondence" / "metrics.json"  # one evaluation's folder
        files = [one] if one.is_file() else sorted(folder.glob("*/correspondence/metrics.json"))
        if not files:
            raise SystemExit(f"{folder}: no correspondence/metrics.json or "
                             f"*/correspondence/metrics.json")
        for path in files:
            for (curve, steps), figures in points(json.loads(path.read_text())).items():
                if not re.search(keep, curve):
                    continue
                cell = table.setdefault(name, {}).setdefault(curve, {}).setdefault(
                    steps, {})
                cell.setdefault(seed, figures)  # the first evaluation found
    return table


def markdown(table: dict) -> str:
    """A table per set: a row per curve and steps, the per-seed and mean figures."""
    lines = []
    for name, curves in table.items():
        seeds = sorted({s for c in curves.values() for cell in c.values() for s in cell})
        lines += [f"### {name}", "", "| model | steps | " + " | ".join(
            f"seed {s}: multi / single" for s in seeds) + " | mean multi | mean single |",
            "|---|---|" + "---|" * (len(seeds) + 2)]
        for curve in sorted(curves):
            for steps in sorted(curves[curve]):
                cell = curves[curve][steps]
                row = [f"{cell[s].get('multi_object', float('nan')):.3f} / "
                       f"{cell[s].get('single_object', float('nan')):.3f}" if s in cell
                       else "" for s in seeds]
                means = [np.mean([cell[s][k] for s in cell if k in cell[s]]) for k in KINDS]
                lines.append(f"| {curve} | {steps} | " + " | ".join(row)
                             + f" | {means[0]:.3f} ({len(cell)}) | {means[1]:.3f} |")
        lines.append("")
    return "\n".join(lines)


def plot(table: dict, path: Path) -> None:
    """Multi- and single-object fractions against steps: a panel per set and kind, a line per
    curve and seed (clutter-scale curves solid, plain ones dashed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(KINDS), len(table), figsize=(5.5 * len(table), 7),
                             squeeze=False)
    colours = {}
    for col, (name, curves) in enumerate(table.items()):
        for row, kind in enumerate(KINDS):
            ax = axes[row][col]
            for curve in sorted(curves):
                colour = colours.setdefault(curve.split("@")[0], f"C{len(colours)}")
                seeds = sorted({s for cell in curves[curve].values() for s in cell})
                for seed in seeds:
                    xs = [t for t in sorted(curves[curve]) if seed in curves[curve][t]
                          and kind in curves[curve][t][seed]]
                    ys = [curves[curve][t][seed][kind] for t in xs]
                    ax.plot(xs, ys, marker="o", color=colour,
                            linestyle="-" if "@" in curve else "--",
                            label=curve if seed == seeds[0] else None)
            ax.set(title=f"{name}: {kind.replace('_', '-')} pairs", xlabel="training steps",
                   ylabel="fraction within 0.05 of the diagonal")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    from cadon_viz.data.files import atomic_write_text

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", nargs="+", required=True, help="SET:SEED=FOLDER")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--curves", default="", help="keep the curves this regex finds")
    args = parser.parse_args(argv)
    table = collect([parse_run(r) for r in args.runs], args.curves)
    args.out.mkdir(parents=True, exist_ok=True)
    text = markdown(table)
    atomic_write_text(args.out / "curve.md", text)
    serial = {name: {curve: {str(t): {str(s): v for s, v in cell.items()}
                             for t, cell in c.items()} for curve, c in curves.items()}
              for name, curves in table.items()}
    atomic_write_text(args.out / "curve.json", json.dumps(serial, indent=1))
    plot(table, args.out / "curve.png")
    print(text)
    print(json.dumps({"out": str(args.out), "sets": list(table)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
