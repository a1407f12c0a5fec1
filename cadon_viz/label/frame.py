"""One frame under the labelling panel: the objects it offers, its labels, what a click
on it hits and which keypoint name comes next. No viser and no writes here; the panel is a
thin layer over these functions and :class:`~cadon_viz.label.store.LabelStore`.

Pixels follow docs/keypoints.md: ``u`` is the column, ``v`` the row, the centre of the
top-left pixel at ``(0, 0)``; a label must satisfy ``-0.5 <= u < width - 0.5``.
"""

from __future__ import annotations

import math

import numpy as np

from cadon_viz.data.scene import ObjectInfo, Scene
from cadon_viz.label.schema import Schema
from cadon_viz.label.store import Label, LabelKey

ImageKey = tuple[str, int]  # (scene name, frame index)


def snap(u: float, v: float, width: int, height: int, step: float = 0.1
         ) -> tuple[float, float] | None:
    """A click's continuous pixel position rounded to ``step``; None outside the image."""
    if not (-0.5 <= u < width - 0.5 and -0.5 <= v < height - 0.5):
        return None
    su, sv = round(round(u / step) * step, 6), round(round(v / step) * step, 6)
    # rounding may push a click at the very edge onto the excluded border
    su = min(max(su, -0.5), width - 0.5 - step)
    sv = min(max(sv, -0.5), height - 0.5 - step)
    return su, sv


def instance_at(instance_mask: np.ndarray, u: float, v: float) -> int:
    """The instance id under pixel ``(u, v)`` (0 = background or outside the image)."""
    col, row = int(math.floor(u + 0.5)), int(math.floor(v + 0.5))
    h, w = instance_mask.shape[:2]
    if not (0 <= col < w and 0 <= row < h):
        return 0
    return int(instance_mask[row, col])


def labelable_objects(scene: Scene, schema: Schema, instance_mask: np.ndarray | None = None
                      ) -> list[ObjectInfo]:
    """The scene's objects of a schema category, in id order; with ``instance_mask``, only
    those seen in the frame (an object hidden in this frame has nothing to label)."""
    known = set(schema.names())
    objects = [o for o in scene.meta.objects if o.category in known and not o.distractor]
    if not objects and scene.meta.kind == "single_object" and len(schema.categories) == 1:
        objects = [ObjectInfo(1, None, schema.categories[0].name)]  # unlabelled sequence
    if instance_mask is not None:
        present = set(np.unique(instance_mask).tolist())
        objects = [o for o in objects if o.instance_id in present]
    return sorted(objects, key=lambda o: o.instance_id)


def object_title(obj: ObjectInfo) -> str:
    """``#2 can (can_04)``: how an object is named in the GUI."""
    return f"#{obj.instance_id} {obj.category}" + (f" ({obj.object})" if obj.object else "")


def image_labels(labels: dict[LabelKey, Label], image: ImageKey) -> dict[LabelKey, Label]:
    """The labels of one frame."""
    return {k: v for k, v in labels.items() if (k.scene, k.frame) == image}


def nearest_label(labels: dict[LabelKey, Label], u: float, v: float, radius: float
                  ) -> LabelKey | None:
    """The label closest to ``(u, v)`` within ``radius`` pixels (ties: the smaller key)."""
    best, best_d = None, radius
    for key in sorted(labels):
        label = labels[key]
        d = math.hypot(label.u - u, label.v - v)
        if d <= best_d and (best is None or d < best_d):
            best, best_d = key, d
    return best


def next_name(names: tuple[str, ...], done: set[str], after: str | None = None) -> str:
    """The first name not in ``done`` after ``after`` (wrapping); ``after`` itself, or the
    first name, when every name is done."""
    start = names.index(after) + 1 if after in names else 0
    for i in range(len(names)):
        name = names[(start + i) % len(names)]
        if name not in done:
            return name
    return after if after in names else names[0]


def labels_markdown(labels: dict[LabelKey, Label], objects: list[ObjectInfo], schema: Schema,
                    selected: int | None) -> str:
    """The panel's list: each object's count, and every keypoint of the selected object."""
    lines = []
    for o in objects:
        names = schema.category(o.category).keypoints
        mine = {k.name: v for k, v in labels.items() if k.object_id == o.instance_id}
        lines += ["", f"**{object_title(o)}**: {len(mine)}/{len(names)}", ""]
        if o.instance_id != selected:
            continue
        for n in names:
            lab = mine.get(n)
            if lab is None:
                lines.append(f"- {n}: to do")
            else:
                state = "visible" if lab.visibility == 2 else "occluded"
                lines.append(f"- {n}: ({lab.u:.1f}, {lab.v:.1f}) {state}, {lab.annotator}")
    return "\n".join(lines).strip() or "No object of the schema's categories in this frame."
