"""Quality against training steps: every kept checkpoint of some runs, scored on one benchmark.

    .venv/bin/python scripts/steps_curve.py --benchmark results/cb/keypoints.json \
        --runs runs/cb/don runs/cb/don-soft --steps 250 500 1000 2000 --out results/cb/curve

For each step, ``cadon-viz eval correspondence`` scores the runs' checkpoints of that step on
the same pairs, with paired differences against the first run (``OUT/step_NNNNNN/``). Then
the script writes ``OUT/curve.md`` (a table per target kind: fraction under 0.05 with its
95% interval, median error, AUC, and the paired difference to the first run),
``OUT/curve.png`` (the fraction under 0.05 against steps, with the intervals) and
``OUT/curve.json``. A step already scored (its metrics.json exists) is not scored again.
The last stdout line is JSON.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from cadon_viz.model.checkpoint import model_name

KINDS = ("single_object", "multi_object", "single_object_cross_instance")


def _label(stem: Path) -> str:
    """The method name ``cadon-viz eval correspondence`` gives a checkpoint stem."""
    return model_name(stem, json.loads(stem.with_suffix(".json").read_text()))


def _named(run: Path, step: int, folder: Path) -> Path:
    """The run's checkpoint of ``step`` linked as ``folder/models/<run name>``, so runs of
    one variant get names of their own in the evaluation."""
    stem = run / "checkpoints" / f"step_{step:06d}"
    if not stem.with_suffix(".json").exists():
        sys.exit(f"{stem}.json: no checkpoint of step {step} (train with --keep-checkpoints)")
    link = folder / "models" / run.name
    link.parent.mkdir(parents=True, exist_ok=True)
    for suffix in (".json", ".safetensors"):
        target = link.with_suffix(suffix)
        if not target.exists():
            target.symlink_to(stem.with_suffix(suffix).resolve())
    return link


def score_step(benchmark: Path, runs: list[Path], step: int, out: Path, cli: str) -> dict:
    folder = out / f"step_{step:06d}"
    stems = [_named(run, step, folder) for run in runs]
    if not (folder / "metrics.json").exists():
        subprocess.run([cli, "eval", "correspondence", "--benchmark", str(benchmark),
                        "--models", *map(str, stems), "--reference", _label(stems[0]),
                        "--out", str(folder)], check=True)
    metrics = json.loads((folder / "metrics.json").read_text())
    names = {_label(stem): run.name for run, stem in zip(runs, stems, strict=True)}
    row: dict = {}
    for kind in KINDS:
        for label, m in metrics.get(kind, {}).items():
            if label in names:
                row.setdefault(kind, {})[names[label]] = {
                    "under_0.05": m["under_0.05"], "ci95": m["ci95"]["under_0.05"],
                    "median": m["median"], "auc_0.10": m["auc_0.10"], "pairs": m["pairs"]}
        for label, d in metrics.get("paired", {}).get(kind, {}).items():
            method = label.split(" - ")[0]
            if method in names and kind in row:
                row[kind][names[method]]["paired_under_0.05"] = d["under_0.05"]
    return row


def markdown(curve: dict[int, dict], runs: list[str]) -> str:
    lines = []
    for kind in KINDS:
        if not any(kind in row for row in curve.values()):
            continue
        lines += [f"\n**{kind.replace('_', ' ')}** (fraction under 0.05 [95% interval]; "
                  f"median; AUC@0.10; paired difference to {runs[0]})\n",
                  "| steps | " + " | ".join(runs) + " |", "|---" * (len(runs) + 1) + "|"]
        for step, row in sorted(curve.items()):
            cells = []
            for name in runs:
                m = row.get(kind, {}).get(name)
                if m is None:
                    cells.append("")
                    continue
                low, high = m["ci95"]
                cell = f"{m['under_0.05']:.3f} [{low:.3f}, {high:.3f}]; {m['median']:.3f}; " \
                       f"{m['auc_0.10']:.3f}"
                p = m.get("paired_under_0.05")
                if p is not None and name != runs[0]:
                    cell += f"; {p['difference']:+.3f} [{p['low']:+.3f}, {p['high']:+.3f}]"
                cells.append(cell)
            lines.append(f"| {step} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(curve: dict[int, dict], runs: list[str], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = [k for k in KINDS[:2] if any(k in row for row in curve.values())]
    fig, axes = plt.subplots(1, len(kinds), figsize=(5 * len(kinds), 3.6), squeeze=False)
    steps = sorted(curve)
    for ax, kind in zip(axes[0], kinds, strict=True):
        for name in runs:
            xs = [s for s in steps if name in curve[s].get(kind, {})]
            ms = [curve[s][kind][name] for s in xs]
            y = [m["under_0.05"] for m in ms]
            err = [[m["under_0.05"] - m["ci95"][0] for m in ms],
                   [m["ci95"][1] - m["under_0.05"] for m in ms]]
            ax.errorbar(xs, y, yerr=err, marker="o", capsize=3, label=name)
        ax.set_title(kind.replace("_", " "))
        ax.set_xlabel("training steps")
        ax.set_ylabel("fraction of matches within 0.05 of the diagonal")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--benchmark", type=Path, required=True)
    parser.add_argument("--runs", type=Path, nargs="+", required=True)
    parser.add_argument("--steps", type=int, nargs="+", required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--cli", default=str(Path(sys.executable).parent / "cadon-viz"))
    args = parser.parse_args()
    names = [run.name for run in args.runs]
    if len(set(names)) != len(names):
        sys.exit(f"runs need distinct folder names, got {names}")
    args.out.mkdir(parents=True, exist_ok=True)
    curve = {step: score_step(args.benchmark, args.runs, step, args.out, args.cli)
             for step in args.steps}
    (args.out / "curve.md").write_text(markdown(curve, names))
    plot(curve, names, args.out / "curve.png")
    (args.out / "curve.json").write_text(json.dumps(curve, indent=1))
    print(markdown(curve, names))
    print(json.dumps({"steps": sorted(curve), "runs": names, "out": str(args.out)}))


if __name__ == "__main__":
    main()
