"""How a labelling folder names its dataset portably: a path relative to the folder, the
generator recipe that recreates a simulated dataset, and a content fingerprint.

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
import os
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cadon_viz.data.errors import DatasetError
from cadon_viz.data.scene import Dataset, Scene

RECIPE_KEYS = ("preset", "seed", "width", "height", "meshes", "categories")
_DIGITS = 6


@dataclass(frozen=True)
class Recipe:
    """The ``cadon-viz generate`` settings of a simulated dataset."""

    preset: str
    seed: int
    width: int
    height: int
    meshes: str | None = None
    categories: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in RECIPE_KEYS if getattr(self, k) is not None}

    @staticmethod
    def from_dict(raw: Any, where: Path) -> Recipe:
        """Parses a recorded recipe; raises :class:`DatasetError` naming ``where``."""
        try:
            return Recipe(str(raw["preset"]), _int(raw["seed"]), _int(raw["width"]),
                          _int(raw["height"]),
                          *(str(raw[k]) if raw.get(k) else None for k in RECIPE_KEYS[4:]))
        except (TypeError, KeyError, ValueError):
            raise DatasetError(where, "dataset.generator needs preset, seed, width and "
                                      f"height (integers), not {raw!r}") from None

    def command(self, out: Path) -> str:
        """The ``cadon-viz generate`` command line that recreates the dataset in ``out``."""
        args = ["cadon-viz", "generate", "--out", _shown(out), "--preset", self.preset,
                "--seed", str(self.seed), "--width", str(self.width),
                "--height", str(self.height)]
        if self.meshes:
            args += ["--meshes", self.meshes, "--categories", self.categories or "CATEGORIES"]
        return shlex.join(args)


def _int(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(value)
    return value


def _shown(path: Path) -> str:
    """``path`` relative to the working directory when it lies below it, else absolute."""
    resolved = Path(os.path.abspath(path))
    try:
        return str(resolved.relative_to(Path.cwd()))
    except ValueError:
        return str(resolved)


def recipe_of(dataset: Dataset) -> Recipe | None:
    """The generator settings recorded in the dataset's ``scene.yaml`` files (None for a
    dataset that was not generated, or whose scenes disagree)."""
    found = set()
    for scene in dataset.scenes:
        gen = (scene.meta.ground_truth or {}).get("generator")
        if not isinstance(gen, dict):
            return None
        found.add(tuple(gen.get(k) for k in RECIPE_KEYS))
    if len(found) != 1:
        return None
    values = dict(zip(RECIPE_KEYS, found.pop(), strict=True))
    try:
        return Recipe.from_dict(values, dataset.root)
    except DatasetError:
        return None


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


def relative_to(folder: Path, target: Path) -> str:
    """``target`` as a POSIX path relative to ``folder`` (both made absolute first)."""
    return Path(os.path.relpath(os.path.abspath(target), os.path.abspath(folder))).as_posix()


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
