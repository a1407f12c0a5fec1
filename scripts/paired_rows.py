"""One option against its reference, seed by seed, on the same pairs: a markdown table.

    .venv/bin/python scripts/paired_rows.py --label "don-clutter-softmax-d16 - don-clutter-d16" \
        --runs cans-books:0=results/s10/cb/seed0 cans-books:1=results/s10/cb/seed1 \
        ycb:0=results/s10/ycb/seed0

Each run is the ``--out`` folder of one ``cadon-viz eval correspondence`` (one training seed),
named ``SET:SEED``. Per run and target kind the table shows the two models' fractions within
0.05 and the paired difference with its 95% bootstrap interval (metrics.json ``paired``);
per set with two or more seeds the mean +- standard deviation over seeds and a t-interval of
the mean. The last line printed is JSON.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import tyro

from cadon_viz.eval.intervals import seed_spread, seed_t_interval

KINDS = ("multi_object", "single_object")


@dataclass(frozen=True)
class Args:
    """Options of paired_rows.py.

    Attributes:
        label: The paired label, ``"MODEL - REFERENCE"`` as metrics.json names it.
        runs: ``SET:SEED=FOLDER`` for every evaluation.
    """

    label: str
    runs: tuple[str, ...]


def parse_run(text: str) -> tuple[str, int, Path]:
    """``SET:SEED=FOLDER`` -> (set, seed, folder)."""
    name, sep, folder = text.partition("=")
    set_name, colon, seed = name.partition(":")
    if not sep or not colon or not seed.isdigit():
        raise SystemExit(f"ERROR bad run {text!r}: expected SET:SEED=FOLDER")
    return set_name, int(seed), Path(folder)


def run_row(metrics: dict, label: str, kind: str) -> dict | None:
    """The two models' figures and the paired difference of one run and kind, or None."""
    paired = metrics.get("paired", {}).get(kind, {}).get(label)
    if paired is None:
        return None
    model, reference = label.split(" - ")
    d = paired["under_0.05"]
    return {"reference": metrics[kind][reference]["under_0.05"],
            "model": metrics[kind][model]["under_0.05"],
            "difference": d["difference"], "low": d["low"], "high": d["high"]}


def main(args: Args) -> None:
    rows: dict = {}
    for text in args.runs:
        set_name, seed, folder = parse_run(text)
        path = folder / "metrics.json"
        if not path.is_file():
            raise SystemExit(f"ERROR {path}: no metrics.json (run cadon-viz eval "
                             f"correspondence --out {folder} first)")
        metrics = json.loads(path.read_text())
        for kind in KINDS:
            row = run_row(metrics, args.label, kind)
            if row is None:
                raise SystemExit(f"ERROR {path}: no paired {args.label!r} for {kind}")
            rows.setdefault(set_name, {}).setdefault(seed, {})[kind] = row
    model, reference = args.label.split(" - ")
    print(f"| set, seed | multi-object < 0.05, {reference} -> {model} | paired | "
          f"single-object < 0.05 | paired |")
    print("|---|---|---|---|---|")
    summary: dict = {}
    for set_name, by_seed in rows.items():
        for seed, kinds in sorted(by_seed.items()):
            cells = []
            for kind in KINDS:
                r = kinds[kind]
                cells += [f"{r['reference']:.3f} -> {r['model']:.3f}",
                          f"{r['difference']:+.3f} [{r['low']:+.3f}, {r['high']:+.3f}]"]
            print(f"| {set_name}, {seed} | " + " | ".join(cells) + " |")
        if len(by_seed) > 1:
            cells = []
            for kind in KINDS:
                values = [k[kind]["difference"] for k in by_seed.values()]
                spread = seed_spread(values)
                low, high = seed_t_interval(values)
                summary.setdefault(set_name, {})[kind] = {**spread, "t95": [low, high]}
                cells += ["", f"{spread['mean']:+.3f} +- {spread['std']:.3f}, "
                              f"t [{low:+.3f}, {high:+.3f}]"]
            seeds = ", ".join(str(s) for s in sorted(by_seed))
            print(f"| {set_name}, seeds {seeds} | " + " | ".join(cells) + " |")
    print(json.dumps({"label": args.label, "runs": rows, "over_seeds": summary}))


if __name__ == "__main__":
    main(tyro.cli(Args))
