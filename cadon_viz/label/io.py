"""Schemas, export, import and progress of the labelling tool.

A schema (``labelling/schemas/NAME.yaml``) names the keypoints of each category::

    name: shipped
    categories:
      - name: can
        keypoints: [top_rim_front, bottom_center]
        skeleton: [[top_rim_front, bottom_center]]
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from cadon_viz.data import layout
from cadon_viz.data.errors import DatasetError
from cadon_viz.data.files import read_yaml
from cadon_viz.data.keypoints import (
    NOT_LABELLED,
    Category,
    ImageRecord,
    Instance,
    Keypoint,
    KeypointFile,
    Provenance,
    load_keypoints,
    now_iso,
)
from cadon_viz.data.scene import Dataset
from cadon_viz.label.store import Edit, Label, LabelKey, LabelStore


@dataclass(frozen=True)
class Schema:
    """Keypoint names per category for one labelling task."""

    name: str
    categories: tuple[Category, ...]

    def category(self, name: str) -> Category:
        for c in self.categories:
            if c.name == name:
                return c
        raise KeyError(name)

    def names(self) -> list[str]:
        return [c.name for c in self.categories]


def load_schema(path: Path | str) -> Schema:
    """Reads a schema yaml; raises :class:`DatasetError` naming the file on any problem."""
    path = Path(path)
    raw = read_yaml(path)
    if not isinstance(raw, dict) or not isinstance(raw.get("categories"), list):
        raise DatasetError(path, "schema must be a mapping with a 'categories' list")
    categories = []
    for i, c in enumerate(raw["categories"], start=1):
        if not isinstance(c, dict) or not isinstance(c.get("name"), str):
            raise DatasetError(path, f"categories[{i - 1}] needs a 'name'")
        names = c.get("keypoints")
        if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
            raise DatasetError(path, f"category {c['name']!r} needs a non-empty keypoints list")
        if len(set(names)) != len(names):
            raise DatasetError(path, f"category {c['name']!r} repeats a keypoint name")
        skeleton = []
        for edge in c.get("skeleton") or []:
            if not (isinstance(edge, list) and len(edge) == 2 and set(edge) <= set(names)):
                raise DatasetError(path, f"category {c['name']!r}: bad skeleton edge {edge!r}")
            skeleton.append((edge[0], edge[1]))
        categories.append(Category(i, c["name"], tuple(names), tuple(skeleton)))
    if len({c.name for c in categories}) != len(categories):
        raise DatasetError(path, "two categories share a name")
    return Schema(str(raw.get("name", path.stem)), tuple(categories))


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


def edits_from_keypoints(path: Path | str) -> tuple[list[Edit], Path | None]:
    """Edits that recreate every labelled keypoint of a keypoints.json file, and the
    dataset root the file records (None if it records none)."""
    path = Path(path)
    content = load_keypoints(path)
    edits = []
    for k in content.keypoints:
        if k.visibility == NOT_LABELLED:
            continue
        inst = content.instance(k.instance)
        image = content.image(inst.image)
        edits.append(Edit(
            LabelKey(image.scene, image.frame, inst.object_id, k.name),
            Label(content.category(inst.category).name, k.u, k.v, k.visibility,
                  content.provenance.annotator, content.provenance.time),
            client="import",
        ))
    root = None
    if content.dataset:
        root = Path(content.dataset)
        root = root if root.is_absolute() else path.parent / root
    return edits, root


def edits_from_don_yaml(path: Path | str, schema: Schema, category: str,
                        object_id: int = 1) -> list[Edit]:
    """Edits from a Dense Object Nets annotation yaml.

    The file is a list of pairs ``{image_a: {scene_name, image_idx, pixels: [{u, v}]},
    image_b: {...}}``; pixel ``i`` of both images is the same physical point, imported as
    the ``i``-th keypoint name of ``category`` in the schema.
    """
    path = Path(path)
    raw = read_yaml(path)
    if not isinstance(raw, list):
        raise DatasetError(path, "expected a list of image_a/image_b pairs")
    try:
        names = schema.category(category).keypoints
    except KeyError:
        raise DatasetError(
            path, f"category {category!r} is not in schema {schema.name!r}"
        ) from None
    edits = []
    for i, pair in enumerate(raw):
        for side in ("image_a", "image_b"):
            entry = pair.get(side) if isinstance(pair, dict) else None
            try:
                scene, frame = str(entry["scene_name"]), int(entry["image_idx"])
                pixels = [(float(p["u"]), float(p["v"])) for p in entry["pixels"]]
            except (TypeError, KeyError, ValueError):
                raise DatasetError(
                    path, f"pair {i} {side}: needs scene_name, image_idx and pixels [{{u, v}}]"
                ) from None
            if len(pixels) > len(names):
                raise DatasetError(path, f"pair {i} {side}: {len(pixels)} pixels but category "
                                         f"{category!r} has {len(names)} keypoints")
            for name, (u, v) in zip(names, pixels, strict=False):
                edits.append(Edit(LabelKey(scene, frame, object_id, name),
                                  Label(category, u, v, 2, "dense-object-nets", now_iso()),
                                  client="import"))
    return edits


def edit_problems(edits: list[Edit], dataset: Dataset, schema: Schema | None) -> list[str]:
    """Why each imported edit would not make a valid label (empty when all are fine).

    Checks that the scene and frame exist, the position is finite and inside the image
    (docs/keypoints.md), the visibility is 1 or 2, and, with a schema, that the category
    and keypoint name are in it.
    """
    problems = []
    scenes = {s.name: s for s in dataset.scenes}
    for i, edit in enumerate(edits):
        key, label = edit.key, edit.label
        where = f"keypoint {i} ({key.scene} frame {key.frame}, {key.name!r})"
        scene = scenes.get(key.scene)
        if scene is None:
            problems.append(f"{where}: no scene {key.scene!r} in {dataset.root}")
            continue
        if key.frame not in scene.poses:
            problems.append(f"{where}: scene {key.scene} has no frame {key.frame}")
            continue
        if label is None:
            continue
        _, width, height = scene.camera
        if not all(math.isfinite(x) for x in (label.u, label.v)):
            problems.append(f"{where}: position ({label.u}, {label.v}) is not finite")
        elif not (-0.5 <= label.u < width - 0.5 and -0.5 <= label.v < height - 0.5):
            problems.append(f"{where}: ({label.u:g}, {label.v:g}) is outside the "
                            f"{width}x{height} image")
        if label.visibility not in (1, 2):
            problems.append(f"{where}: visibility must be 1 or 2, not {label.visibility}")
        if schema is not None:
            try:
                names = schema.category(label.category).keypoints
            except KeyError:
                problems.append(f"{where}: category {label.category!r} is not in schema "
                                f"{schema.name!r}")
                continue
            if key.name not in names:
                problems.append(f"{where}: {key.name!r} is not a keypoint of "
                                f"{label.category!r} in schema {schema.name!r}")
    return problems


def check_edits(edits: list[Edit], dataset: Dataset, schema: Schema | None,
                source: Path) -> None:
    """Raises :class:`DatasetError` naming ``source`` and the first problems, if any."""
    problems = edit_problems(edits, dataset, schema)
    if problems:
        more = f" (and {len(problems) - 3} more)" if len(problems) > 3 else ""
        raise DatasetError(source, f"{len(problems)} of {len(edits)} keypoints cannot be "
                                   f"imported, nothing was: {'; '.join(problems[:3])}{more}")


@dataclass(frozen=True)
class ImageProgress:
    scene: str
    frame: int
    labelled: int
    expected: int


def progress(store: LabelStore, dataset: Dataset, schema: Schema,
             kind: str = "multi_object") -> list[ImageProgress]:
    """Labelled vs expected keypoints for every frame of scenes of ``kind``.

    Expected = keypoints of the schema for each labelled-category object in scene.yaml.
    """
    counts = Counter((k.scene, k.frame) for k in store.labels())
    out = []
    known = set(schema.names())
    for scene in dataset.by_kind(kind):  # type: ignore[arg-type]
        per_frame = sum(
            len(schema.category(o.category).keypoints)
            for o in scene.meta.objects if o.category in known and not o.distractor
        )
        for index in scene.indices:
            out.append(ImageProgress(scene.name, index, counts.get((scene.name, index), 0),
                                     per_frame))
    return out
