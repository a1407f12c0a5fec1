"""One option against its reference, seed by seed, on the same pairs: a markdown table.

    .venv/bin/python scripts/paired_rows.py --label "don-clutter-softmax-d16 - don-clutter-d16" \
        --runs cans-books:0=results/s10/cb/seed0 cans-books:1=results/s10/cb/seed1 \
        ycb:0=results/s10/ycb/seed0,results/s10/ycb/landing0

Each run is the ``--out`` folder of one ``cadon-viz eval correspondence`` (one training seed),
named ``SET:SEED``, optionally followed by ``,FOLDER`` of a ``cadon-viz eval landing`` of the
same models; or, for models evaluated apart, ``SET:SEED=PAIRED.json[,PAIRED.json]``: the
``--out`` files of ``cadon-viz eval pair`` over their correspondence and landing folders
(each holds the two figures and their paired difference). Per run the table shows the two
models' fractions within 0.05 (multi- and single-object pairs) and the paired difference with
its 95% bootstrap interval (metrics.json ``paired``), and with a landing folder the same for
the clicks on the clicked category, with the plain search and with the search above the table
(landing.json ``paired`` and its ``depth_foreground`` split, left out where a landing holds
no such pair: ``eval landing`` pairs a clutter scale with its own model in the main rows
only); per set with two or more seeds the mean +- standard deviation over seeds and a
t-interval of the mean. The last line printed is JSON.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import tyro

from cadon_viz.eval.intervals import seed_spread, seed_t_interval

KINDS = ("multi_object", "single_object")
CLICKS = ("clicks", "clicks_above_table")
TITLES = {"multi_object": "multi-object < 0.05", "single_object": "single-object < 0.05",
          "clicks": "clicks on the category", "clicks_above_table": "the same, above the table"}


@dataclass(frozen=True)
class Args:
    """Options of paired_rows.py.

    Attributes:
        label: The paired label, ``"MODEL - REFERENCE"`` as metrics.json names it.
        runs: ``SET:SEED=FOLDER[,LANDING]`` for every evaluation.
    """

    label: str
    runs: tuple[str, ...]


def parse_run(text: str) -> tuple[str, int, Path, Path | None]:
    """``SET:SEED=FOLDER[,LANDING]`` -> (set, seed, folder, landing folder or None)."""
    name, sep, folders = text.partition("=")
    set_name, colon, seed = name.partition(":")
    folder, _, landing = folders.partition(",")
    if not sep or not colon or not seed.isdigit() or not folder:
        raise SystemExit(f"ERROR bad run {text!r}: expected SET:SEED=FOLDER[,LANDING]")
    return set_name, int(seed), Path(folder), Path(landing) if landing else None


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


def landing_row(landing: dict, label: str, kind: str) -> dict | None:
    """The clicks on the clicked category of the two models and their paired difference."""
    table = landing if kind == "clicks" else landing.get("splits", {}).get("depth_foreground", {})
    paired = table.get("paired", {}).get(label)
    if paired is None:
        return None
    model, reference = label.split(" - ")
    return {"reference": table["models"][reference]["category"],
            "model": table["models"][model]["category"], **paired}


def pair_file_row(paired: dict, label: str, kind: str) -> dict | None:
    """The same row from an ``eval pair`` output: correspondence kinds' ``under_0.05``, the
    clicks' ``category`` (``clicks_above_table`` as the pair names that search)."""
    part = paired.get(label, {}).get(kind)
    if part is None:
        return None
    figure = part.get("under_0.05", part.get("category"))
    return {k: figure[k] for k in ("reference", "model", "difference", "low", "high")}


def read_json(path: Path, command: str) -> dict:
    if not path.is_file():
        target = path if command == "pair" else path.parent
        raise SystemExit(f"ERROR {path}: no {path.name} (run cadon-viz eval {command} --out "
                         f"{target} first)")
    return json.loads(path.read_text())


def main(args: Args) -> None:
    rows: dict = {}
    for text in args.runs:
        set_name, seed, folder, landing_folder = parse_run(text)
        sources = []
        for source in (folder, landing_folder):
            if source is None:
                continue
            if source.suffix == ".json":  # an `eval pair` output: kinds and clicks as named
                sources.append((source, "pair", (*KINDS, *CLICKS), pair_file_row))
            elif source is folder:
                sources.append((folder / "metrics.json", "correspondence", KINDS, run_row))
            else:
                sources.append((source / "landing.json", "landing", CLICKS, landing_row))
        for path, command, kinds, read_row in sources:
            data = read_json(path, command)
            if command == "pair" and not any(read_row(data, args.label, k) for k in kinds):
                raise SystemExit(f"ERROR {path}: no paired {args.label!r} (it pairs "
                                 f"{', '.join(data) or 'nothing'})")
            for kind in kinds:
                row = read_row(data, args.label, kind)
                if row is None and (kind == "clicks_above_table" or command == "pair"):
                    continue  # pairs --reference alone takes in splits; a pair file holds
                    # correspondence or clicks: the column is left out
                if row is None:
                    raise SystemExit(f"ERROR {path}: no paired {args.label!r} for {kind}")
                rows.setdefault(set_name, {}).setdefault(seed, {})[kind] = row
    kinds_shown = [k for k in (*KINDS, *CLICKS)
                   if all(k in r for seeds in rows.values() for r in seeds.values())]
    model, reference = args.label.split(" - ")
    print(f"| set, seed ({reference} -> {model}) | "
          + " | ".join(f"{TITLES[k]} | paired" for k in kinds_shown) + " |")
    print("|---|" + "---|---|" * len(kinds_shown))
    summary: dict = {}
    for set_name, by_seed in rows.items():
        for seed, kinds in sorted(by_seed.items()):
            cells = []
            for kind in kinds_shown:
                r = kinds[kind]
                cells += [f"{r['reference']:.3f} -> {r['model']:.3f}",
                          f"{r['difference']:+.3f} [{r['low']:+.3f}, {r['high']:+.3f}]"]
            print(f"| {set_name}, {seed} | " + " | ".join(cells) + " |")
        if len(by_seed) > 1:
            cells = []
            for kind in kinds_shown:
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
