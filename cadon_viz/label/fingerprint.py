"""The content fingerprint that tells whether a dataset is the one a labelling folder was
made on.

The fingerprint is a SHA-256 over what fixes where every keypoint lies in every image:
for each scene (in name order) its name, kind, split and objects with their poses
(``scene.yaml``, less the renderer's name), the camera intrinsics and image size, and
every frame's camera pose, floats rounded to 1e-6. It leaves out the rendered pixels:
another OpenGL implementation draws the same scene from the same viewpoints with a few
pixel values changed, and that does not move a label. Another seed, size, preset or
object set changes it.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from cadon_viz.data.errors import DatasetError
from cadon_viz.data.scene import Dataset, Scene
from cadon_viz.label.recipe import RECIPE_KEYS, Recipe, recipe_of

_DIGITS = 6


def _rounded(value: Any) -> Any:
    if isinstance(value, float):
        return round(value, _DIGITS) + 0.0  # no "-0.0"
    if isinstance(value, dict):
        return {str(k): _rounded(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_rounded(v) for v in value]
    return value


def scene_record(scene: Scene) -> dict[str, Any]:
    """What the fingerprint covers of one scene (see the module docstring)."""
    meta = scene.meta.to_dict()
    meta.pop("mesh", None)  # a TSDF reconstruction made later does not move labels
    truth = dict(meta.get("ground_truth") or {})
    truth.pop("renderer", None)
    if isinstance(truth.get("generator"), dict):
        truth["generator"] = {k: v for k, v in truth["generator"].items()
                              if k not in ("meshes", "categories")}  # machine paths
    if truth:
        meta["ground_truth"] = truth
    K, width, height = scene.camera
    return _rounded({
        "name": scene.name, "meta": meta, "K": K.tolist(), "size": [width, height],
        "poses": {str(i): T.tolist() for i, T in scene.poses.items()},
    })


def fingerprint(dataset: Dataset) -> str:
    """``sha256:<hex>`` of every scene's :func:`scene_record`."""
    digest = hashlib.sha256()
    for scene in sorted(dataset.scenes, key=lambda s: s.name):
        text = json.dumps(scene_record(scene), sort_keys=True, separators=(",", ":"))
        digest.update(text.encode("utf-8") + b"\n")
    return f"sha256:{digest.hexdigest()}"


def check_matches(dataset: Dataset, recorded: str, recipe: Recipe | None, where: Path) -> None:
    """Refuses a dataset whose fingerprint is not ``recorded``.

    Raises:
        DatasetError: naming the dataset, the recorded file and, when both recipes are
            known, which generator setting differs.
    """
    actual = fingerprint(dataset)
    if actual == recorded:
        return
    reason = ""
    found = recipe_of(dataset)
    if recipe is not None and found is not None and found != recipe:
        diffs = [f"{k} {getattr(found, k)!r} (labelled: {getattr(recipe, k)!r})"
                 for k in RECIPE_KEYS if getattr(found, k) != getattr(recipe, k)]
        reason = f"; it was generated with {', '.join(diffs)}"
    hint = f" Recreate the labelled one with `{recipe.command(dataset.root)}` into an " \
           "empty folder." if recipe is not None else ""
    raise DatasetError(
        dataset.root, f"this is not the dataset {where} was labelled on: fingerprint "
        f"{actual[:19]}..., recorded {recorded[:19]}...{reason}. Its images would put the "
        f"labels in the wrong places.{hint}")
