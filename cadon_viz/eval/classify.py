"""The paper's input-type table: how well K-means on frame features finds classes.

Training images come from training sequences, test images from *unseen
sequences of known instances* (for every object instance with two or more
training-split sequences, its last sequence is held out). K-means is fitted on the training
features with K = number of categories and K = number of instance classes;
clusters are mapped to labels by the Hungarian assignment on the training set
and the mapping is scored on the test set (accuracy), alongside NMI and ARI.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cadon_viz.data.scene import Dataset, Frame, Scene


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


def map_clusters(train_clusters: np.ndarray, train_labels: np.ndarray) -> dict[int, int]:
    """Cluster -> label by the Hungarian assignment maximising training agreement."""
    from scipy.optimize import linear_sum_assignment

    table = np.zeros((train_clusters.max() + 1, train_labels.max() + 1), dtype=np.int64)
    np.add.at(table, (train_clusters, train_labels), 1)
    rows, cols = linear_sum_assignment(table, maximize=True)
    return {int(r): int(c) for r, c in zip(rows, cols, strict=True)}


def score(train_x, train_y, test_x, test_y, k: int, seed: int = 0) -> dict[str, float]:
    """K-means on train, Hungarian mapping from train, accuracy / NMI / ARI on test."""
    from sklearn.cluster import KMeans
    from sklearn.metrics import adjusted_rand_score, normalized_mutual_info_score

    km = KMeans(n_clusters=k, n_init=10, random_state=seed).fit(train_x)
    mapping = map_clusters(km.labels_, train_y)
    test_clusters = km.predict(test_x)
    predicted = np.array([mapping.get(int(c), -1) for c in test_clusters])
    return {
        "accuracy": float(np.mean(predicted == test_y)),
        "nmi": float(normalized_mutual_info_score(test_y, test_clusters)),
        "ari": float(adjusted_rand_score(test_y, test_clusters)),
    }


def _features(featuriser, samples, batch: int = 32) -> np.ndarray:
    out = []
    for s in range(0, len(samples), batch):
        chunk = samples[s : s + batch]
        out.append(featuriser.featurise_frames([f for _, f in chunk]))
    return np.concatenate(out).astype(np.float32)


def classify_table(
    dataset: Dataset,
    featurisers: dict[str, object],
    n_train: int = 600,
    n_test: int = 2000,
    seed: int = 0,
) -> dict[str, dict[str, dict[str, float]]]:
    """``{featuriser: {"category" | "instance": {accuracy, nmi, ari}}}`` plus sample sizes."""
    split = held_out_split(dataset)
    train = sample_frames(split.train, n_train, seed)
    test = sample_frames(split.test, n_test, seed + 1)
    results: dict[str, dict[str, dict[str, float]]] = {}
    for name, featuriser in featurisers.items():
        featuriser.fit([list(s.frames) for s in split.train])  # type: ignore[attr-defined]
        train_x, test_x = _features(featuriser, train), _features(featuriser, test)
        row = {}
        for level in ("category", "instance"):
            attr = "category" if level == "category" else "object"
            names = sorted({getattr(s.meta.objects[0], attr) for s, _ in train + test})
            code = {n: i for i, n in enumerate(names)}
            ty = np.array([code[getattr(s.meta.objects[0], attr)] for s, _ in train])
            sy = np.array([code[getattr(s.meta.objects[0], attr)] for s, _ in test])
            row[level] = {**score(train_x, ty, test_x, sy, len(names), seed), "k": len(names)}
        row["sizes"] = {"train_images": len(train), "test_images": len(test)}
        results[name] = row
    return results


def markdown_table(results: dict[str, dict[str, dict[str, float]]]) -> str:
    """The table as markdown, one row per featuriser."""
    first = next(iter(results.values()))
    kc, ki = first["category"]["k"], first["instance"]["k"]
    lines = [
        f"| input | category acc (K={kc}) | NMI | ARI | instance acc (K={ki}) | NMI | ARI |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in results.items():
        c, i = r["category"], r["instance"]
        lines.append(
            f"| {name} | {c['accuracy']:.3f} | {c['nmi']:.3f} | {c['ari']:.3f} | "
            f"{i['accuracy']:.3f} | {i['nmi']:.3f} | {i['ari']:.3f} |"
        )
    sizes = first["sizes"]
    lines.append("")
    lines.append(f"{sizes['train_images']} training images, {sizes['test_images']} test images "
                 "from held-out sequences of known instances.")
    return "\n".join(lines) + "\n"
