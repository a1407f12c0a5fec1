"""Evaluation pairs of a keypoint benchmark, for simulated and hand-labelled files alike.

A pair is a named keypoint on the object of a single-object *query* image and
every visible keypoint of the same name on objects of the same category in a
*target* image (single- or multi-object). A predicted match counts against the
nearest of those targets: matching any same-category instance is correct.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cadon_viz.data.keypoints import VISIBLE, KeypointFile


@dataclass(frozen=True)
class EvalPair:
    """One query keypoint and its acceptable answers in one target image.

    Attributes:
        query_image: Image id of the single-object query image.
        query_uv: ``(u, v)`` of the query keypoint.
        keypoint: Keypoint name.
        category: Category name.
        target_image: Image id of the target image.
        target_uv: ``(M, 2)`` positions of the same keypoint on every same-category
            instance visible in the target.
    """

    query_image: int
    query_uv: tuple[float, float]
    keypoint: str
    category: str
    target_image: int
    target_uv: np.ndarray


def evaluation_pairs(
    content: KeypointFile,
    target_kind: str = "multi_object",
    max_pairs: int | None = None,
    seed: int = 0,
) -> list[EvalPair]:
    """All (or a seeded sample of ``max_pairs``) evaluation pairs.

    Args:
        content: A validated keypoint file.
        target_kind: ``single_object`` or ``multi_object`` target images.
        max_pairs: Keep at most this many pairs, sampled without replacement.
        seed: Seed of that sample.
    """
    images = {i.id: i for i in content.images}
    cats = {c.id: c.name for c in content.categories}
    # visible keypoints grouped as image -> (category, name) -> [uv]
    visible: dict[int, dict[tuple[int, str], list[tuple[float, float]]]] = {}
    instances = {i.id: i for i in content.instances}
    for k in content.keypoints:
        if k.visibility != VISIBLE:
            continue
        inst = instances[k.instance]
        visible.setdefault(inst.image, {}).setdefault((inst.category, k.name), []).append(
            (k.u, k.v)
        )
    queries = [
        (img_id, key, uv)
        for img_id, groups in visible.items()
        if images[img_id].kind == "single_object"
        for key, uvs in groups.items()
        for uv in uvs
    ]
    targets = [i for i in visible if images[i].kind == target_kind]
    pairs = []
    for q_img, (cat, name), uv in queries:
        for t_img in targets:
            if images[t_img].scene == images[q_img].scene:
                continue  # never match within the query's own sequence
            answers = visible[t_img].get((cat, name))
            if answers:
                pairs.append(EvalPair(q_img, uv, name, cats[cat], t_img, np.asarray(answers)))
    if max_pairs is not None and len(pairs) > max_pairs:
        keep = np.random.default_rng(seed).choice(len(pairs), size=max_pairs, replace=False)
        pairs = [pairs[i] for i in sorted(keep)]
    return pairs


def pair_error(pair: EvalPair, predicted_uv: np.ndarray, width: int, height: int) -> float:
    """Distance from a predicted match to the nearest acceptable answer, over the diagonal."""
    d = np.linalg.norm(pair.target_uv - np.asarray(predicted_uv, dtype=np.float64), axis=1)
    return float(d.min() / np.hypot(width, height))


def same_instance(content: KeypointFile, pairs: list[EvalPair]) -> np.ndarray:
    """``bool (P,)``: the target holds the query's own object instance (not just its category).

    Instances are compared by their instance class name (``Instance.object``); a pair whose
    query or target instances carry no name counts as not the same instance.
    """
    cats = {c.name: c.id for c in content.categories}
    objects: dict[tuple[int, int], set[str]] = {}
    for inst in content.instances:
        if inst.object is not None:
            objects.setdefault((inst.image, inst.category), set()).add(inst.object)
    out = np.zeros(len(pairs), dtype=bool)
    for i, pair in enumerate(pairs):
        cat = cats.get(pair.category)
        query = objects.get((pair.query_image, cat), set())
        target = objects.get((pair.target_image, cat), set())
        out[i] = bool(query & target)
    return out
