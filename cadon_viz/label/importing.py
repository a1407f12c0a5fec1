"""What ``cadon-label import`` reads: the edits that recreate the keypoints of a
keypoints.json or a Dense Object Nets annotation yaml, and the checks that refuse a whole
file before any of it reaches the journal."""

from __future__ import annotations

import math
from pathlib import Path

from cadon_viz.data.errors import DatasetError
from cadon_viz.data.files import read_yaml
from cadon_viz.data.keypoints import NOT_LABELLED, load_keypoints, now_iso
from cadon_viz.data.scene import Dataset
from cadon_viz.label.schema import Schema
from cadon_viz.label.store import Edit, Label, LabelKey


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
