"""The graph diagnostics of docs/graph.md: featurisers x W+ kind x scale x negative draw.

    .venv/bin/python scripts/graph_sweep.py /tmp/cb [--featurisers shape-colour contrastive raw]

Builds the graph of the dataset's training sequences once per featuriser, W+ kind and
feature scale (at most 50 frames per sequence, as ``cadon-viz train`` does), then measures the
walks of each negative-draw rule on it (``cadon_viz.graph.diagnostics``). Prints one
markdown table; the last line is JSON with every row. Ground-truth categories are used to
report only.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cadon_viz.data import Dataset
from cadon_viz.graph.config import GraphConfig
from cadon_viz.graph.diagnostics import graph_diagnostics
from cadon_viz.graph.features import FeaturiserConfig, featurise_sequences, make_featuriser
from cadon_viz.graph.pipeline import with_diagnostics
from cadon_viz.graph.similarity import build_similarity_graph

DRAWS = (("confidence", 1.0), ("confidence", 2.0), ("confidence", 4.0), ("confidence", 6.0),
         ("confidence", 8.0), ("complement", 1.0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--featurisers", nargs="+", default=["shape-colour", "contrastive", "raw"])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    scenes = Dataset.open(args.dataset).training_sequences()
    rows = []
    print("| featuriser | W+ | scale | negatives | edges | edge precision | positives same cat. "
          "| negatives other cat. | negatives per anchor | classes found | purity |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name in args.featurisers:
        feats = featurise_sequences(
            scenes, make_featuriser(name, FeaturiserConfig(seed=args.seed)), max_frames=50)
        for w_plus in ("count", "cooccurrence"):
            for scale in ("none", "rms"):
                config = GraphConfig(w_plus=w_plus, scale=scale, seed=args.seed)
                graph = with_diagnostics(build_similarity_graph(
                    feats.features, feats.sequence, feats.names, feats.labels, feats.objects,
                    config, name))
                for negatives, power in DRAWS:
                    walker = graph.walker(negatives=negatives, negative_power=power)
                    d = graph_diagnostics(graph, walker)
                    rule = f"c^{power:g}" if negatives == "confidence" else "1 - P"
                    row = {"featuriser": name, "w_plus": w_plus, "scale": scale,
                           "negatives": rule, **d}
                    rows.append(row)
                    print(f"| {name} | {w_plus} | {scale} | {rule} | {d['edges']} | "
                          f"{_fmt(d.get('edge_precision'))} | "
                          f"{_fmt(d['positive_same_sequence'] + d['positive_same_category'])} | "
                          f"{_fmt(d['negative_other_category'])} | "
                          f"{d['negative_perplexity']:.1f} | {d.get('classes_found')} | "
                          f"{_fmt(d.get('class_purity'))} |", flush=True)
    print(json.dumps(rows))


def _fmt(value) -> str:
    return "-" if value is None else f"{value:.3f}"


if __name__ == "__main__":
    main()
