"""The simulation's keypoints of a frame as labels: the proposals the keyboard review
accepts, moves or deletes."""

from __future__ import annotations

from cadon_viz.data.keypoints import OCCLUDED, VISIBLE, now_iso
from cadon_viz.data.scene import Scene
from cadon_viz.label.schema import Schema
from cadon_viz.label.store import Label, LabelKey

SIMULATION = "simulation"  # the annotator of a label nobody has reviewed yet


def sim_labels(scene: Scene, frame: int, schema: Schema) -> dict[LabelKey, Label]:
    """The simulated ground truth of one frame as labels (annotator ``simulation``).

    Follows :func:`cadon_viz.eval.benchmark.build_benchmark`: a keypoint projected inside
    the image is visible (2) or occluded (1) by the renderer's depth test; outside, none.
    Only schema categories and names are kept.

    Raises:
        DatasetError: if the scene has no simulation keypoint file.
    """
    from cadon_viz.data import layout
    from cadon_viz.data.scene_files import read_projected_keypoints

    truth = read_projected_keypoints(layout.projected_keypoints_path(scene.path))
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
