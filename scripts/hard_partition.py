"""DON+Hard's classes of the training sequences at some seeds, against the categories.

    .venv/bin/python scripts/hard_partition.py /tmp/cb --graph results/cb16/graph/graph.npz \
        --seeds 0 1 2 --compare runs/cb/don-hard-d16 runs/cb/don-gt-d16

Runs the training's own path (the given graph with its frame features, the projection net,
K-means into K classes) and says per seed whether the classes split the sequences exactly as
the ground-truth categories do (read to report only). When they do, a DON+Hard run draws
exactly what the DON+GT run of the same seed draws: its sampler only asks whether two
sequences' classes differ. ``--compare HARD GT`` also says whether two trained runs hold the
same weights. The last line is JSON.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--graph", type=Path, required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--classes", type=int, default=2)
    parser.add_argument("--compare", type=Path, nargs=2, metavar=("HARD", "GT"))
    args = parser.parse_args()

    from cadon_viz.data import Dataset
    from cadon_viz.train.class_aware import ground_truth_classes, hard_classes
    from cadon_viz.train.config import ClassAwareConfig
    from cadon_viz.train.graph_setup import training_graph

    scenes = Dataset.open(args.dataset).training_sequences()
    truth = ground_truth_classes(scenes).classes
    cfg = ClassAwareConfig(classes=args.classes)
    out = {}
    for seed in args.seeds:
        setup = training_graph(scenes, cfg, args.graph, seed, features=True)
        found = hard_classes(setup, cfg, seed)
        same = bool(np.array_equal(found[:, None] == found[None, :],
                                   truth[:, None] == truth[None, :]))
        out[seed] = {"sizes": np.bincount(found).tolist(), "same_partition": same}
        print(f"seed {seed}: class sizes {out[seed]['sizes']}, the categories' partition: {same}")
    if args.compare:
        from safetensors.numpy import load_file

        a, b = (load_file(str(Path(r) / "model.safetensors")) for r in args.compare)
        same = a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
        print(f"{args.compare[0]} and {args.compare[1]}: "
              f"{'the same weights' if same else 'different weights'}")
        out["same_weights"] = same
    print(json.dumps(out))


if __name__ == "__main__":
    main()
