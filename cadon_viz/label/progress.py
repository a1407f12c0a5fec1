"""How far the labelling is: labelled against expected keypoints per frame, the text the
panel shows, and which image comes next."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from cadon_viz.data.scene import Dataset
from cadon_viz.label.frame import ImageKey
from cadon_viz.label.schema import Schema
from cadon_viz.label.store import LabelStore


@dataclass(frozen=True)
class ImageProgress:
    """Labelled and expected keypoint counts of one frame."""

    scene: str
    frame: int
    labelled: int
    expected: int


def offered_scenes(dataset: Dataset, kind: str) -> list:
    """The scenes of ``kind`` offered for labelling: for ``multi_object`` the evaluation's
    clutter scenes only (:meth:`Dataset.evaluation_clutter`), never training clutter scenes,
    whose labels would put training images into the benchmark."""
    if kind == "multi_object":
        return dataset.evaluation_clutter()
    return dataset.by_kind(kind)  # type: ignore[arg-type]


def progress(store: LabelStore, dataset: Dataset, schema: Schema,
             kind: str = "multi_object") -> list[ImageProgress]:
    """Labelled vs expected keypoints for every frame of scenes of ``kind``.

    Expected = keypoints of the schema for each labelled-category object in scene.yaml.
    """
    counts = Counter((k.scene, k.frame) for k in store.labels())
    out = []
    known = set(schema.names())
    for scene in offered_scenes(dataset, kind):
        per_frame = sum(
            len(schema.category(o.category).keypoints)
            for o in scene.meta.objects if o.category in known and not o.distractor
        )
        for index in scene.indices:
            out.append(ImageProgress(scene.name, index, counts.get((scene.name, index), 0),
                                     per_frame))
    return out


def step_image(rows: list[ImageProgress], current: ImageKey, direction: int,
               todo_only: bool = False) -> ImageKey | None:
    """The image before (``direction=-1``) or after (``+1``) ``current`` in ``rows``, or the
    nearest one in that direction with keypoints still to do; None if there is none."""
    keys = [(r.scene, r.frame) for r in rows]
    start = keys.index(current) if current in keys else (-1 if direction > 0 else len(keys))
    i = start + direction
    while 0 <= i < len(rows):
        if not todo_only or rows[i].labelled < rows[i].expected:
            return keys[i]
        i += direction
    return None


def progress_text(rows: list[ImageProgress], image: ImageKey) -> str:
    """``this image 3/17 · overall 40/400 keypoints, 2/24 images complete``."""
    done = sum(min(r.labelled, r.expected) for r in rows)
    total = sum(r.expected for r in rows)
    complete = sum(r.expected > 0 and r.labelled >= r.expected for r in rows)
    here = next((r for r in rows if (r.scene, r.frame) == image), None)
    mine = f"this image {here.labelled}/{here.expected}" if here else "this image -"
    todo = sum(r.labelled < r.expected for r in rows)
    return (f"{mine} · overall {done}/{total} keypoints, {complete}/{len(rows)} images "
            f"complete, {todo} to do")
