"""Where the clicks on each clicked category land, from the outcomes that `cadon-viz eval
landing` saved (outcomes.npz): the ``category_NAME`` rows of its splits, for evaluations run
before it wrote them, and for models of different evaluations side by side.

    .venv/bin/python scripts/landing_by_category.py --dataset /tmp/ycb320 \
        --models "don=results/a/landing" "don-soft=results/b/landing" --reference don \
        --out results/by_category.json

The clicks are drawn again from the dataset with the evaluation's settings (its defaults
here; pass the ones it ran with) and must be the ones the files scored: the script refuses
files whose key differs. Ground truth (the clicked object's category) is read to report only.
The last line printed is JSON.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro

from cadon_viz.data.files import atomic_write_text
from cadon_viz.data.scene import Dataset
from cadon_viz.eval.landing import sample_clicks
from cadon_viz.eval.landing_rates import OUTCOMES, LandingResult
from cadon_viz.eval.landing_split import category_splits, split_rows
from cadon_viz.eval.outcomes import LANDING_FILE, clicks_key, load_scored
from cadon_viz.eval.pair_runs import parse_named


@dataclass(frozen=True)
class Args:
    """Options of landing_by_category.py.

    Attributes:
        dataset: The dataset the evaluations ran on.
        models: ``NAME=FOLDER`` each: a model and the ``--out`` folder of the `eval landing`
            that scored it.
        reference: The model the others are paired with (default: the first).
        frames_per_scene: As the evaluation's ``--frames-per-scene``.
        clicks_per_frame: As its ``--clicks-per-frame``.
        seed: As its ``--seed``.
        training_sequences: As its ``--training-sequences``.
        out: Optional JSON file of the rows.
    """

    dataset: Path
    models: tuple[str, ...]
    reference: str | None = None
    frames_per_scene: int = 4
    clicks_per_frame: int = 10
    seed: int = 0
    training_sequences: int = 0
    out: Path | None = None


def load_results(models: tuple[str, ...], key: str) -> list[LandingResult]:
    """One result per ``NAME=FOLDER``, its plain search's outcomes, checked against ``key``."""
    results = []
    for spec in models:
        name, folder = parse_named(spec)
        scored = load_scored(folder / LANDING_FILE)
        if scored.keys.get("clicks") != key:
            raise SystemExit(f"ERROR {folder / LANDING_FILE}: scored other clicks than these "
                             "settings draw (pass the evaluation's --frames-per-scene, "
                             "--clicks-per-frame, --seed and --training-sequences)")
        methods = scored.arrays["clicks"]
        if name not in methods:
            raise SystemExit(f"ERROR {folder / LANDING_FILE}: scores no model {name!r}; it "
                             f"scores {', '.join(methods)}")
        results.append(LandingResult(name, np.asarray(methods[name], dtype=np.int64)))
    return results


def table(rows: dict) -> str:
    """Markdown: one line per category and model, then the paired differences (the rows of
    landing.md's **Splits**)."""
    lines, paired = split_rows(rows)
    head = ["| split | model | clicks | matches | on the clicked category [95%] | "
            + " | ".join(k.replace("_", " ") for k in OUTCOMES) + " |",
            "|---|---|---|---|---|" + "---|" * len(OUTCOMES)]
    if paired:
        lines += ["", "| split | paired (same clicks) | difference [95%] |", "|---|---|---|",
                  *paired]
    return "\n".join(head + lines)


def main(args: Args) -> None:
    ds = Dataset.open(args.dataset)
    clicks, targets, _ = sample_clicks(ds, args.frames_per_scene, args.clicks_per_frame,
                                       args.seed, args.training_sequences)
    results = load_results(args.models, clicks_key(clicks, targets))
    reference = args.reference or results[0].model
    if reference not in {r.model for r in results}:
        raise SystemExit(f"ERROR --reference {reference!r} is none of the models")
    rows = category_splits(results, clicks, reference, args.seed)
    print(table(rows))
    if args.out is not None:
        atomic_write_text(args.out, json.dumps(rows, indent=1) + "\n")
        print(f"wrote {args.out}")
    print(json.dumps(rows))


if __name__ == "__main__":
    main(tyro.cli(Args))
