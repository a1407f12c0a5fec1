"""Similarity-graph build time: n = 100, 150, 300, 1,000 sequences x 100 frames x 2048-d.

Run with no arguments: ``python bench/graph.py``. The features are random with planted
classes (10 Gaussian class centres, a per-sequence offset, per-frame noise), generated once
for n = 1,000; the smaller runs use the first n sequences. Only
``build_similarity_graph`` is timed (default ``GraphConfig``: N_l = 5, N_g = 300,
lambda = 0.1), not the data generation. Targets on 2 cores: <= 30 s at n = 1,000, and at
n = 150 at least 40x faster than the RWS reference code (github chrisjtan/RWS,
``build_graph.py``), which took 131 s for n = 150 on this 2-core machine; that reference
time is quoted (``RWS_N150_S``), not re-measured here, as RWS's code is not part of this
project.

Approximation used by the global K-means (100,000 x 2048 frames, 300 clusters), see
``cadon_viz/graph/kmeans.py``: greedy k-means++ seeding on a random projection to 64-d of a
uniform subsample of 16 x 300 = 4,800 frames, 20 Lloyd iterations on that subsample, then one
full Lloyd update over all frames and a final assignment pass (float32 matrix products in
chunks of 16,384 frames): two passes over the full data instead of a converged Lloyd run.

Besides the timings each size reports the stage times and, as a sanity check that the fast
path still builds a useful graph (not timed): how many same-class and different-class pairs
get an edge, and the agreement with the planted classes of Louvain communities on W and of
HDBSCAN on W-. With N_g = 300 global clusters for only 10 planted classes every class is
spread over ~30 global clusters, so W+ and hence W are sparse, and at small n (few frames per
global cluster) modularity splits classes; HDBSCAN on W- does not depend on N_g.
The last stdout line is one JSON object
``{"n100_s": ..., "n150_s": ..., "n300_s": ..., "n1000_s": ..., "rws_n150_over_ours": ...}``.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass

import numpy as np
import torch
import tyro

from cadon_viz.graph.classes import agreement, discover_classes
from cadon_viz.graph.similarity import GraphConfig, build_similarity_graph

SIZES = (100, 150, 300, 1000)
RWS_N150_S = 131.0
FRAMES = 100
DIM = 2048
CLASSES = 10


@dataclass(frozen=True)
class GraphBenchConfig:
    """The graph benchmark has no options: its sizes are ``SIZES`` sequences of ``FRAMES``
    frames with ``DIM``-d features, so that runs compare."""


def planted_features(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(features (n * FRAMES, DIM) float32, sequence ids, class per sequence)``."""
    rng = np.random.default_rng(seed)
    classes = rng.integers(0, CLASSES, n)
    centres = rng.standard_normal((CLASSES, DIM), dtype=np.float32)
    features = np.empty((n * FRAMES, DIM), dtype=np.float32)
    for i in range(n):
        block = features[i * FRAMES : (i + 1) * FRAMES]
        rng.standard_normal(out=block, dtype=np.float32)
        block *= 0.5
        block += centres[classes[i]] + 0.3 * rng.standard_normal(DIM, dtype=np.float32)
    return features, np.repeat(np.arange(n), FRAMES), classes


class StageTimer:
    """Progress callback that adds up the wall time spent in each build stage."""

    def __init__(self) -> None:
        self.stages: dict[str, float] = {}
        self.mark = time.perf_counter()

    def __call__(self, stage: str, done: int, total: int) -> None:
        now = time.perf_counter()
        self.stages[stage] = self.stages.get(stage, 0.0) + now - self.mark
        self.mark = now

    def __str__(self) -> str:
        return ", ".join(f"{k} {v:.1f} s" for k, v in self.stages.items())


def main() -> None:
    tyro.cli(GraphBenchConfig, description=__doc__.splitlines()[0])
    print(f"torch threads: {torch.get_num_threads()}, cpus: {os.cpu_count()}", flush=True)
    t0 = time.perf_counter()
    features, sequence, classes = planted_features(max(SIZES))
    print(f"generated {features.shape} features in {time.perf_counter() - t0:.1f} s", flush=True)
    result = {}
    for n in SIZES:
        frames = n * FRAMES
        timer = StageTimer()
        start = timer.mark
        graph = build_similarity_graph(
            features[:frames], sequence[:frames], config=GraphConfig(), progress=timer
        )
        seconds = time.perf_counter() - start
        result[f"n{n}_s"] = round(seconds, 2)
        print(f"n = {n}: {seconds:.2f} s ({timer})", flush=True)
        same = classes[:n, None] == classes[None, :n]
        off = ~np.eye(n, dtype=bool)
        print(
            f"  W > 0 for {(graph.W[same & off] > 0).mean():.1%} of same-class pairs, "
            f"{(graph.W[~same] > 0).mean():.1%} of different-class pairs"
        )
        for method in ("louvain", "hdbscan"):
            found = discover_classes(graph.W, graph.W_minus, method, seed=0)
            print(f"  {method}: {agreement(found.labels, classes[:n].tolist())}", flush=True)
    result["rws_n150_over_ours"] = round(RWS_N150_S / result["n150_s"], 1)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
