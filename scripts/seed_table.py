"""Mean and spread over training seeds of the correspondence figures.

    .venv/bin/python scripts/seed_table.py results/cb/correspondence results/cb_seed1/correspondence

Each argument is the ``--out`` folder of one ``cadon-viz eval correspondence`` run (one
training seed, the same benchmark and pair sample). Prints, per target kind and method, the
mean, standard deviation (over seeds), minimum and maximum of the fraction under 0.05, the
median error and the AUC, then the same for every paired difference; the last line is JSON.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from cadon_viz.eval.intervals import seed_spread

FIGURES = ("under_0.05", "median", "auc_0.10")


def collect(folders: list[Path]) -> dict:
    values: dict = {}
    for folder in folders:
        metrics = json.loads((folder / "metrics.json").read_text())
        paired = metrics.pop("paired", {})
        for kind, per_method in metrics.items():
            for name, m in per_method.items():
                for key in FIGURES:
                    values.setdefault(kind, {}).setdefault(name, {}).setdefault(key, []).append(
                        m[key])
        for kind, table in paired.items():
            for label, d in table.items():
                for key in FIGURES:
                    values.setdefault(f"paired {kind}", {}).setdefault(label, {}).setdefault(
                        key, []).append(d[key]["difference"])
    return {kind: {name: {key: seed_spread(v) for key, v in figs.items()}
                   for name, figs in per.items()} for kind, per in values.items()}


def main() -> None:
    folders = [Path(a) for a in sys.argv[1:]]
    if not folders:
        sys.exit(__doc__)
    table = collect(folders)
    for kind, per in table.items():
        print(f"\n**{kind}** (over up to {len(folders)} seeds: mean +- std [min, max])\n")
        print("| method | <0.05 | median | AUC@0.10 |\n|---|---|---|---|")
        for name, figs in per.items():
            cells = [f"{s['mean']:.3f} +- {s['std']:.3f} [{s['min']:.3f}, {s['max']:.3f}]"
                     if s["runs"] > 1 else f"{s['mean']:.3f} (1 seed)"
                     for s in (figs[k] for k in FIGURES)]
            print(f"| {name} | " + " | ".join(cells) + " |")
    print(json.dumps(table))


if __name__ == "__main__":
    main()
