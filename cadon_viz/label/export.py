"""What ``cadon-label export`` writes: the labels as a benchmark keypoint file
(docs/keypoints.md)."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from cadon_viz.data import layout
from cadon_viz.data.errors import DatasetError
from cadon_viz.data.keypoints import (
    ImageRecord,
    Instance,
    Keypoint,
    KeypointFile,
    Provenance,
    now_iso,
)
from cadon_viz.data.scene import Dataset
from cadon_viz.label.schema import Schema
from cadon_viz.label.store import Label, LabelKey


def export_keypoints(
    labels: dict[LabelKey, Label], dataset: Dataset, schema: Schema, annotator: str = "labelling"
) -> KeypointFile:
    """Builds a keypoint file from labels (validate it with ``save_keypoints``)."""
    images: dict[tuple[str, int], ImageRecord] = {}
    instances: dict[tuple[str, int, int], Instance] = {}
    keypoints = []
    for key in sorted(labels):
        label = labels[key]
        try:
            cat = schema.category(label.category)
        except KeyError:
            raise DatasetError(
                Path(dataset.root), f"label {key} has category {label.category!r}, which the "
                f"schema {schema.name!r} does not define"
            ) from None
        if (key.scene, key.frame) not in images:
            scene = dataset.scene(key.scene)
            _, width, height = scene.camera
            images[(key.scene, key.frame)] = ImageRecord(
                len(images) + 1, key.scene, key.frame,
                str(layout.rgb_path(scene.path, key.frame).relative_to(dataset.root)),
                width, height, scene.meta.kind,
            )
        image = images[(key.scene, key.frame)]
        ikey = (key.scene, key.frame, key.object_id)
        if ikey not in instances:
            objects = {o.instance_id: o for o in dataset.scene(key.scene).meta.objects}
            obj = objects.get(key.object_id)
            instances[ikey] = Instance(
                len(instances) + 1, image.id, cat.id, key.object_id, obj.object if obj else None
            )
        elif instances[ikey].category != cat.id:
            raise DatasetError(
                Path(dataset.root), f"object {key.object_id} of {key.scene} frame {key.frame} is "
                "labelled with two categories"
            )
        keypoints.append(
            Keypoint(instances[ikey].id, key.name, label.u, label.v, label.visibility)
        )
    annotators = Counter(label.annotator for label in labels.values())
    who = annotator if not annotators else ", ".join(a for a, _ in annotators.most_common())
    return KeypointFile(
        schema.categories, tuple(images.values()), tuple(instances.values()), tuple(keypoints),
        Provenance(who, now_iso(), "cadon-label"),
    )
