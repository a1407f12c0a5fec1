"""Pure helpers of the labelling panel: what a click means, which image comes next, and the
simulation auto-labels of a frame. No viser and no writes here; the panel is a thin layer
over these functions and :class:`~cadon_viz.label.store.LabelStore`.

Pixels follow docs/keypoints.md: ``u`` is the column, ``v`` the row, the centre of the
top-left pixel at ``(0, 0)``; a label must satisfy ``-0.5 <= u < width - 0.5``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cadon_viz.data.scene import ObjectInfo, Scene
from cadon_viz.label.io import ImageProgress, Schema
from cadon_viz.label.store import Label, LabelKey

ImageKey = tuple[str, int]  # (scene name, frame index)
SIMULATION = "simulation"


@dataclass(frozen=True)
class Target:
    """What one click may act on: an object instance and one of its keypoint names."""

    object_id: int
    name: str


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


def sim_labels(scene: Scene, frame: int, schema: Schema) -> dict[LabelKey, Label]:
    """The simulated ground truth of one frame as labels (annotator ``simulation``).

    Follows :func:`cadon_viz.eval.benchmark.build_benchmark`: a keypoint projected inside
    the image is visible (2) or occluded (1) by the renderer's depth test; outside, none.
    Only schema categories and names are kept.

    Raises:
        DatasetError: if the scene has no simulation keypoint file.
    """
    from cadon_viz.data.keypoints import OCCLUDED, VISIBLE, now_iso
    from cadon_viz.eval.benchmark import read_sim_keypoints

    truth = read_sim_keypoints(scene)
    instances = {int(k): v for k, v in (truth.get("instances") or {}).items()}
    frames = {int(k): v for k, v in (truth.get("frames") or {}).items()}
    _, width, height = scene.camera
    known = {c.name: set(c.keypoints) for c in schema.categories}
    when = now_iso()
    out: dict[LabelKey, Label] = {}
    for instance_id, per_kp in (frames.get(frame) or {}).items():
        category = (instances.get(int(instance_id)) or {}).get("category")
        if category not in known:
            continue
        for name, (u, v, _z, visible) in per_kp.items():
            if name in known[category] and -0.5 <= u < width - 0.5 and -0.5 <= v < height - 0.5:
                out[LabelKey(scene.name, frame, int(instance_id), name)] = Label(
                    category, float(u), float(v), VISIBLE if visible else OCCLUDED,
                    SIMULATION, when)
    return out
