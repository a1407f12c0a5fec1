"""Class discovery against N_g: the full model's category accuracy over many seeds.

    .venv/bin/python scripts/classify_sweep.py /tmp/ycb --n-global 300 50 20 10 5 \
        --seeds 0 1 2 3 4 5 6 7 8 9 --featurisers shape-colour shape-proportion-colour \
        --out results/classify_ng/ycb.json

For every featuriser, N_g and seed it runs the input-type table of ``cadon-viz eval
classify --n-global`` (graph of the training sequences, projection net, K-means, Hungarian
mapping; held-out sequences of known instances as the test set) and keeps the category
accuracy of the full model and of K-means on the features. Beside it, from the same
training sequences and the first seed, the share of sequence pairs the graph joins
(``W > 0``) among pairs of one instance, of two instances of one category and of two
categories. Ground-truth labels are read only to report. Prints a markdown table; the last
line is JSON with every seed's figures (also written to ``--out``).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np


def edge_shares(weights: np.ndarray, objects: Sequence[str],
                categories: Sequence[str]) -> dict[str, float]:
    """Share of node pairs with ``W > 0`` within one instance, across instances of one
    category and across categories (``nan`` where a kind has no pair)."""
    w = np.asarray(weights)
    obj, cat = np.asarray(objects), np.asarray(categories)
    off = ~np.eye(len(w), dtype=bool)
    same_obj, same_cat = obj[:, None] == obj[None], cat[:, None] == cat[None]
    kinds = {"same_instance": same_obj, "same_category": same_cat & ~same_obj,
             "other_category": ~same_cat}
    return {name: float((w[mask & off] > 0).mean()) if (mask & off).any() else float("nan")
            for name, mask in kinds.items()}


def summarise(accuracies: Sequence[float], target: float) -> dict[str, float]:
    """:func:`cadon_viz.eval.intervals.seed_spread` and how many seeds reach ``target``."""
    from cadon_viz.eval.intervals import seed_spread

    a = np.asarray(accuracies, dtype=np.float64)
    return {**seed_spread(a), "at_target": int((a >= target - 1e-9).sum())}


def _row(name: str, n_global: int, full: dict, features: dict, edges: dict) -> str:
    return (f"| {name} | {n_global} | {full['mean']:.3f} +- {full['std']:.3f} | "
            f"{full['min']:.3f} | {full['at_target']} of {full['runs']} | "
            f"{features['mean']:.3f} | {edges['same_instance']:.2f} | "
            f"{edges['same_category']:.2f} | {edges['other_category']:.2f} |")


def main() -> None:
    from cadon_viz.data import Dataset
    from cadon_viz.data.files import atomic_write_text
    from cadon_viz.eval.classify import classify_table, held_out_split
    from cadon_viz.graph.config import GraphConfig
    from cadon_viz.graph.features import FeaturiserConfig, featurise_sequences, make_featuriser
    from cadon_viz.graph.similarity import build_similarity_graph

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--n-global", type=int, nargs="+", default=[300, 50, 20, 10, 5])
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(10)))
    parser.add_argument("--featurisers", nargs="+",
                        default=["shape-colour", "shape-proportion-colour"])
    parser.add_argument("--target", type=float, default=0.97)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    dataset = Dataset.open(args.dataset)
    train = held_out_split(dataset).train
    objects = [s.meta.objects[0].object for s in train]
    categories = [s.meta.objects[0].category for s in train]
    print(f"{args.dataset}: {len(train)} training sequences, seeds {args.seeds}")
    print("| featuriser | N_g | full model, category accuracy | min | seeds >= "
          f"{args.target} | K-means on features | pairs joined: one instance | "
          "two instances, one category | two categories |")
    print("|---|---|---|---|---|---|---|---|---|")
    rows = []
    for name in args.featurisers:
        feats = featurise_sequences(
            train, make_featuriser(name, FeaturiserConfig(seed=args.seeds[0])), max_frames=None)
        for n_global in args.n_global:
            graph = build_similarity_graph(
                feats.features, feats.sequence,
                config=GraphConfig(seed=args.seeds[0], n_global=n_global))
            edges = edge_shares(graph.W, objects, categories)
            full, plain = [], []
            for seed in args.seeds:
                table = classify_table(dataset, {name: make_featuriser(
                    name, FeaturiserConfig(seed=seed))}, seed=seed, n_global=n_global)
                full.append(table[f"{name} (full model)"]["category"]["accuracy"])
                plain.append(table[name]["category"]["accuracy"])
            row = {"featuriser": name, "n_global": n_global, "full_model": full,
                   "features": plain, "edges": edges,
                   "summary": summarise(full, args.target)}
            rows.append(row)
            print(_row(name, n_global, row["summary"], summarise(plain, args.target), edges),
                  flush=True)
    text = json.dumps(rows)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out, text + "\n")
    print(text)


if __name__ == "__main__":
    main()
