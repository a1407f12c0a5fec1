"""The generator recipe of a simulated dataset: the ``cadon-viz generate`` settings its
``scene.yaml`` files record, and the command line that recreates it."""

from __future__ import annotations

import os
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cadon_viz.data.errors import DatasetError
from cadon_viz.data.scene import Dataset

RECIPE_KEYS = ("preset", "seed", "width", "height", "meshes", "categories")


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
