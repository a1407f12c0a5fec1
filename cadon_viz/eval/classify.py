"""The paper's input-type table: how well each input type finds the classes.

Training images come from training sequences, test images from *unseen
sequences of known instances* (for every object instance with two or more
training-split sequences, its last sequence is held out). Two models per input type:

* **full model** (the paper's Table 2): the similarity graph of the training sequences
  built from the features, DON+Hard's projection net trained on its triplets, K-means of the
  projected training frames;
* **features** (a baseline): K-means of the features themselves.

K is the number of categories and the number of instance classes; clusters are mapped to
labels by the Hungarian assignment on the training set and the mapping is scored on the
test set (accuracy), alongside NMI and ARI. Labels are read only to score.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cadon_viz.data.scene import Dataset, Frame, Scene
from cadon_viz.graph.classes import fit_kmeans, hungarian_mapping


@dataclass(frozen=True)
class Split:
    train: tuple[Scene, ...]
    test: tuple[Scene, ...]


def held_out_split(dataset: Dataset) -> Split:
    """Last sequence of every instance that has two or more sequences is held out.

    Raises:
        ValueError: when no instance has a second sequence, or sequences lack labels.
    """
    by_object: dict[str, list[Scene]] = {}
    for scene in dataset.training_sequences():
        objects = scene.meta.objects
        if objects and objects[0].category is None and objects[0].distractor:
            raise ValueError(f"{scene.path}: a distractor's sequence has no category to "
                             "classify; run eval classify on the set without "
                             "--distractor-sequences")
        if not objects or objects[0].object is None or objects[0].category is None:
            raise ValueError(f"{scene.path}: classification needs object and category labels "
                             "in scene.yaml")
        by_object.setdefault(objects[0].object, []).append(scene)
    test = [seqs[-1] for seqs in by_object.values() if len(seqs) >= 2]
    if not test:
        raise ValueError(f"{dataset.root}: no object instance has two sequences to hold one out")
    held = {s.path for s in test}
    train = [s for seqs in by_object.values() for s in seqs if s.path not in held]
    return Split(tuple(train), tuple(test))


def sample_frames(scenes: Sequence[Scene], n: int, seed: int) -> list[tuple[Scene, Frame]]:
    """Up to ``n`` frames drawn without replacement across ``scenes`` (seeded)."""
    pool = [(s, f) for s in scenes for f in s.frames]
    if len(pool) <= n:
        return pool
    keep = np.random.default_rng(seed).choice(len(pool), size=n, replace=False)
    return [pool[i] for i in sorted(keep)]


def score(train_x, train_y, test_x, test_y, k: int, seed: int = 0) -> dict[str, float]:
    """K-means on train, Hungarian mapping from train, accuracy / NMI / ARI on test."""
    from sklearn.metrics import adjusted_rand_score, normalized_mutual_info_score

    km = fit_kmeans(train_x, k, seed)
    mapping = hungarian_mapping(km.labels_, train_y)
    test_clusters = km.predict(test_x)
    predicted = np.array([mapping.get(int(c), -1) for c in test_clusters])
    return {
        "accuracy": float(np.mean(predicted == test_y)),
        "nmi": float(normalized_mutual_info_score(test_y, test_clusters)),
        "ari": float(adjusted_rand_score(test_y, test_clusters)),
    }


def _features(featuriser, frames: Sequence[Frame], batch: int = 32) -> np.ndarray:
    out = [featuriser.featurise_frames(list(frames[s : s + batch]))
           for s in range(0, len(frames), batch)]
    return np.concatenate(out).astype(np.float32) if out else np.zeros((0, 0), np.float32)


def _labels(samples, level: str, names: list[str]) -> np.ndarray:
    attr = "category" if level == "category" else "object"
    code = {n: i for i, n in enumerate(names)}
    return np.array([code[getattr(s.meta.objects[0], attr)] for s, _ in samples])


def full_model_projection(features: np.ndarray, sequence: np.ndarray, seed: int,
                          steps: int = 500, graph_config=None):
    """The graph of the training sequences and the projection net trained on it.

    Returns:
        A function mapping ``(m, F)`` features to ``(m, D)`` projected embeddings.
    """
    import torch

    from cadon_viz.graph.config import GraphConfig
    from cadon_viz.graph.projection import train_projection
    from cadon_viz.graph.similarity import build_similarity_graph

    config = GraphConfig(seed=seed) if graph_config is None else graph_config
    graph = build_similarity_graph(features, sequence, config=config)
    net = train_projection(features, graph, sequence, steps=steps, seed=seed).net

    def project(x: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return net(torch.from_numpy(np.ascontiguousarray(x, np.float32))).numpy()

    return project


def classify_table(
    dataset: Dataset,
    featurisers: dict[str, object],
    n_train: int = 600,
    n_test: int = 2000,
    seed: int = 0,
    full_model: bool = True,
    progress=None,
    n_global: int = 300,
) -> dict[str, dict[str, dict[str, float]]]:
    """``{row: {"category" | "instance": {accuracy, nmi, ari, k}, "sizes", "model", "input"}}``.

    Rows are ``NAME (full model)`` (graph, projection net, K-means) and ``NAME`` (K-means of
    the features) for every featuriser.

    Args:
        dataset: Labelled dataset.
        featurisers: Built featurisers by name (each is fitted on the training sequences).
        n_train: Training images sampled for K-means.
        n_test: Test images sampled.
        seed: Seed of the samples, the graph, the projection net and K-means.
        full_model: Also score the full model.
        progress: Optional ``progress(name)`` called after each featuriser's rows.
        n_global: N_g of the full model's graph (global clusters over the graph's frames).
    """
    from cadon_viz.graph.config import GraphConfig

    graph_config = GraphConfig(seed=seed, n_global=n_global)  # a bad value fails here
    split = held_out_split(dataset)
    train = sample_frames(split.train, n_train, seed)
    test = sample_frames(split.test, n_test, seed + 1)
    every = [(s, f) for s in split.train for f in s.frames]  # the graph's frames
    position = {(s.path, f.index): i for i, (s, f) in enumerate(every)}
    node = {s.path: i for i, s in enumerate(split.train)}
    sequence = np.array([node[s.path] for s, _ in every], dtype=np.int64)
    names = {level: sorted({getattr(s.meta.objects[0], attr) for s, _ in train + test})
             for level, attr in (("category", "category"), ("instance", "object"))}
    truth = {level: (_labels(train, level, n), _labels(test, level, n))
             for level, n in names.items()}
    sizes = {"train_images": len(train), "test_images": len(test),
             "graph_frames": len(every), "graph_sequences": len(split.train),
             "graph_n_global": n_global}
    results: dict[str, dict[str, dict[str, float]]] = {}
    for name, featuriser in featurisers.items():
        featuriser.fit([list(s.frames) for s in split.train])  # type: ignore[attr-defined]
        all_x = _features(featuriser, [f for _, f in every])
        train_x = all_x[[position[(s.path, f.index)] for s, f in train]]
        test_x = _features(featuriser, [f for _, f in test])
        inputs = [("features", name, train_x, test_x)]
        if full_model:
            project = full_model_projection(all_x, sequence, seed, graph_config=graph_config)
            inputs.insert(0, ("full", f"{name} (full model)", project(train_x),
                              project(test_x)))
        for model, row_name, tx, sx in inputs:
            row: dict = {"model": model, "input": name, "sizes": sizes}
            for level, (ty, sy) in truth.items():
                row[level] = {**score(tx, ty, sx, sy, len(names[level]), seed),
                              "k": len(names[level])}
            results[row_name] = row
        if progress is not None:
            progress(name)
    return results


def markdown_table(results: dict[str, dict[str, dict[str, float]]]) -> str:
    """The table as markdown, one row per featuriser."""
    first = next(iter(results.values()))
    kc, ki = first["category"]["k"], first["instance"]["k"]
    lines = [
        f"| input | model | category acc (K={kc}) | NMI | ARI | instance acc (K={ki}) | NMI "
        "| ARI |",
        "|---|---|---|---|---|---|---|---|",
    ]
    label = {"full": "graph + projection + K-means", "features": "K-means on features"}
    for name, r in results.items():
        c, i = r["category"], r["instance"]
        model = r.get("model", "features")
        lines.append(
            f"| {r.get('input', name)} | {label.get(model, model)} | {c['accuracy']:.3f} | "
            f"{c['nmi']:.3f} | {c['ari']:.3f} | {i['accuracy']:.3f} | {i['nmi']:.3f} | "
            f"{i['ari']:.3f} |"
        )
    sizes = first["sizes"]
    lines.append("")
    lines.append(f"{sizes['train_images']} training images, {sizes['test_images']} test images "
                 "from held-out sequences of known instances.")
    if "graph_frames" in sizes:
        n_global = f", N_g = {sizes['graph_n_global']}" if "graph_n_global" in sizes else ""
        lines.append(f"The full model's graph: {sizes['graph_sequences']} training sequences, "
                     f"{sizes['graph_frames']} frames{n_global}.")
    return "\n".join(lines) + "\n"
