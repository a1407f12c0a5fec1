"""The schema of a labelling task: which keypoints each category has.

A schema (``labelling/schemas/NAME.yaml``) names the keypoints of each category::

    name: shipped
    categories:
      - name: can
        keypoints: [top_rim_front, bottom_center]
        skeleton: [[top_rim_front, bottom_center]]
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cadon_viz.data.errors import DatasetError
from cadon_viz.data.files import read_yaml
from cadon_viz.data.keypoints import Category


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
