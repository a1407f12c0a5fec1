"""Mean and spread over training seeds of the correspondence figures.

    .venv/bin/python scripts/seed_table.py results/cb/correspondence results/cb_seed1/correspondence
    .venv/bin/python scripts/seed_table.py --out results/seeds results/s0/eval results/s1/eval

Each argument is the ``--out`` folder of one ``cadon-viz eval correspondence`` run (one
training seed, the same benchmark and pair sample). Prints, per target kind and method, the
mean, standard deviation (over seeds), minimum and maximum of the fraction under 0.05, the
median error and the AUC, then the same for every paired difference; the last line is JSON.
With ``--out FOLDER`` it also writes FOLDER/seeds.md (the tables), seeds.json and
command.txt, which ``cadon-viz report`` picks up.
"""

from __future__ import annotations

import argparse
import json
import shlex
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


def markdown(table: dict, seeds: int) -> str:
    lines = []
    for kind, per in table.items():
        lines += ["", f"**{kind}** (over up to {seeds} seeds: mean +- std [min, max])", "",
                  "| method | <0.05 | median | AUC@0.10 |", "|---|---|---|---|"]
        for name, figs in per.items():
            cells = [f"{s['mean']:.3f} +- {s['std']:.3f} [{s['min']:.3f}, {s['max']:.3f}]"
                     if s["runs"] > 1 else f"{s['mean']:.3f} (1 seed)"
                     for s in (figs[k] for k in FIGURES)]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", type=Path, nargs="+")
    parser.add_argument("--out", type=Path, help="also write seeds.md, seeds.json, command.txt")
    args = parser.parse_args()
    missing = [f for f in args.folders if not (f / "metrics.json").is_file()]
    if missing:
        sys.exit(f"ERROR {missing[0]}: no metrics.json (run cadon-viz eval correspondence "
                 f"--out {missing[0]} first)")
    table = collect(args.folders)
    text = markdown(table, len(args.folders))
    print(text)
    print(json.dumps(table))
    if args.out:
        from cadon_viz.data.files import atomic_write_text

        args.out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out / "seeds.md", text.strip() + "\n")
        atomic_write_text(args.out / "seeds.json", json.dumps(table, indent=1) + "\n")
        command = " ".join(shlex.quote(a) for a in ["python", "scripts/seed_table.py",
                                                     *sys.argv[1:]])
        atomic_write_text(args.out / "command.txt", command + "\n")


if __name__ == "__main__":
    main()
