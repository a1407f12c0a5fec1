"""``keypoints.json``: the keypoint benchmark format (see docs/keypoints.md).

One file holds labelled semantic keypoints on images of a dataset, whether
they come from simulation ground truth or from the labelling tool. Loading
validates everything and raises one :class:`DatasetError` listing every
problem, each naming the file and the record at fault.

Pixel convention: ``(u, v)`` = (column, row) with the *centre* of the top-left
pixel at ``(0, 0)``; a pixel covers ``[c - 0.5, c + 0.5)``, so valid
coordinates satisfy ``-0.5 <= u < width - 0.5`` (same as
:mod:`cadon_viz.geometry`). COCO export shifts by +0.5 (COCO puts the image
corner at 0).
"""

from __future__ import annotations

import datetime as _dt
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from cadon_viz.data.errors import DatasetError, Problem
from cadon_viz.data.files import atomic_write_text

SCHEMA_VERSION = 1
NOT_LABELLED, OCCLUDED, VISIBLE = 0, 1, 2


@dataclass(frozen=True)
class Category:
    id: int
    name: str
    keypoints: tuple[str, ...]
    skeleton: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class ImageRecord:
    id: int
    scene: str
    frame: int
    file: str
    width: int
    height: int
    kind: str = "single_object"  # or "multi_object"


@dataclass(frozen=True)
class Instance:
    id: int
    image: int
    category: int
    object_id: int  # the instance id in the scene's instance mask
    object: str | None = None  # instance class name, when known


@dataclass(frozen=True)
class Keypoint:
    instance: int
    name: str
    u: float
    v: float
    visibility: int = VISIBLE


@dataclass(frozen=True)
class Provenance:
    annotator: str  # a person's name, or "simulation"
    time: str  # ISO 8601, UTC
    tool: str = "cadon-viz"


@dataclass(frozen=True)
class KeypointFile:
    """The validated content of a ``keypoints.json``."""

    categories: tuple[Category, ...]
    images: tuple[ImageRecord, ...]
    instances: tuple[Instance, ...]
    keypoints: tuple[Keypoint, ...]
    provenance: Provenance = field(
        default_factory=lambda: Provenance("unknown", now_iso())
    )
    dataset: str | None = None  # dataset root the image files are relative to, if recorded

    def category(self, id_or_name: int | str) -> Category:
        for c in self.categories:
            if c.id == id_or_name or c.name == id_or_name:
                return c
        raise KeyError(id_or_name)

    def image(self, image_id: int) -> ImageRecord:
        return self._images[image_id]

    def instance(self, instance_id: int) -> Instance:
        return self._instances[instance_id]

    def keypoints_of(self, instance_id: int) -> list[Keypoint]:
        return [k for k in self.keypoints if k.instance == instance_id]

    @property
    def _images(self) -> dict[int, ImageRecord]:
        return {i.id: i for i in self.images}

    @property
    def _instances(self) -> dict[int, Instance]:
        return {i.id: i for i in self.instances}

    def to_dict(self) -> dict[str, Any]:
        return {
            "schema_version": SCHEMA_VERSION,
            "categories": [
                {**asdict(c), "keypoints": list(c.keypoints),
                 "skeleton": [list(s) for s in c.skeleton]}
                for c in self.categories
            ],
            "images": [asdict(i) for i in self.images],
            "instances": [
                {k: v for k, v in asdict(i).items() if v is not None} for i in self.instances
            ],
            "keypoints": [asdict(k) for k in self.keypoints],
            "provenance": asdict(self.provenance),
            **({"dataset": self.dataset} if self.dataset else {}),
        }


def now_iso() -> str:
    return _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")


# --------------------------------------------------------------------------- validation


class _Collector:
    def __init__(self, path: Path):
        self.path = path
        self.problems: list[Problem] = []

    def add(self, where: str, reason: str) -> None:
        self.problems.append(Problem(self.path, f"{where}: {reason}"))

    def fields(self, where: str, record: Any, spec: dict[str, type | tuple]) -> dict | None:
        if not isinstance(record, dict):
            self.add(where, "must be an object")
            return None
        ok = True
        for name, kind in spec.items():
            optional = isinstance(kind, tuple) and type(None) in kind
            if name not in record:
                if not optional:
                    self.add(where, f"missing field {name!r}")
                    ok = False
                continue
            value = record[name]
            if kind is float and isinstance(value, int) and not isinstance(value, bool):
                continue
            if isinstance(value, bool) and kind in (int, float):
                self.add(where, f"{name!r} must be {kind.__name__}, found bool")
                ok = False
            elif not isinstance(value, kind):
                want = kind.__name__ if isinstance(kind, type) else "/".join(
                    k.__name__ for k in kind
                )
                self.add(where, f"{name!r} must be {want}, found {type(value).__name__}")
                ok = False
        return record if ok else None


def _unique(c: _Collector, section: str, records: list[dict]) -> dict[int, dict]:
    seen: dict[int, dict] = {}
    for r in records:
        if r["id"] in seen:
            c.add(f"{section} id {r['id']}", "duplicate id")
        else:
            seen[r["id"]] = r
    return seen


def parse_keypoints(data: Any, path: Path | str = "<keypoints>") -> KeypointFile:
    """Validates parsed JSON and builds a :class:`KeypointFile`.

    Raises:
        DatasetError: listing every problem, each naming ``path`` and the record.
    """
    path = Path(path)
    c = _Collector(path)
    if not isinstance(data, dict):
        raise DatasetError(path, "top level must be a JSON object")
    version = data.get("schema_version")
    if version != SCHEMA_VERSION:
        raise DatasetError(path, f"schema_version must be {SCHEMA_VERSION}, found {version!r}")
    for section in ("categories", "images", "instances", "keypoints"):
        if not isinstance(data.get(section), list):
            c.add(section, "missing or not a list")
    if c.problems:
        raise DatasetError(path, "; ".join(p.reason for p in c.problems), c.problems)

    cats = [r for i, r in enumerate(data["categories"]) if c.fields(
        f"categories[{i}]", r, {"id": int, "name": str, "keypoints": list,
                                "skeleton": (list, type(None))})]
    imgs = [r for i, r in enumerate(data["images"]) if c.fields(
        f"images[{i}]", r, {"id": int, "scene": str, "frame": int, "file": str,
                            "width": int, "height": int, "kind": (str, type(None))})]
    insts = [r for i, r in enumerate(data["instances"]) if c.fields(
        f"instances[{i}]", r, {"id": int, "image": int, "category": int, "object_id": int,
                               "object": (str, type(None))})]
    kps = [(i, r) for i, r in enumerate(data["keypoints"]) if c.fields(
        f"keypoints[{i}]", r, {"instance": int, "name": str, "u": float, "v": float,
                               "visibility": int})]

    cat_by_id = _unique(c, "categories", cats)
    names = [r["name"] for r in cats]
    for name in {n for n in names if names.count(n) > 1}:
        c.add(f"category {name!r}", "duplicate category name")
    categories = []
    for r in cat_by_id.values():
        kp_names = [str(k) for k in r["keypoints"]]
        if len(set(kp_names)) != len(kp_names):
            c.add(f"category {r['name']!r}", "duplicate keypoint name")
        skeleton = []
        for edge in r.get("skeleton") or []:
            if not (isinstance(edge, list) and len(edge) == 2 and set(edge) <= set(kp_names)):
                c.add(f"category {r['name']!r}", f"skeleton edge {edge!r} names unknown keypoints")
            else:
                skeleton.append((edge[0], edge[1]))
        categories.append(Category(r["id"], r["name"], tuple(kp_names), tuple(skeleton)))

    img_by_id = _unique(c, "images", imgs)
    images = []
    for r in img_by_id.values():
        if r["width"] <= 0 or r["height"] <= 0:
            c.add(f"image {r['id']}", f"size must be positive, found {r['width']}x{r['height']}")
        kind = r.get("kind") or "single_object"
        if kind not in ("single_object", "multi_object"):
            c.add(f"image {r['id']}", f"kind must be single_object or multi_object, not {kind!r}")
        images.append(ImageRecord(r["id"], r["scene"], r["frame"], r["file"], r["width"],
                                  r["height"], kind))

    inst_by_id = _unique(c, "instances", insts)
    instances = []
    for r in inst_by_id.values():
        if r["image"] not in img_by_id:
            c.add(f"instance {r['id']}", f"refers to unknown image {r['image']}")
        if r["category"] not in cat_by_id:
            c.add(f"instance {r['id']}", f"unknown category {r['category']}")
        instances.append(Instance(r["id"], r["image"], r["category"], r["object_id"],
                                  r.get("object")))

    keypoints = []
    seen_pairs: set[tuple[int, str]] = set()
    for i, r in kps:
        where = f"keypoints[{i}] ({r['name']!r} of instance {r['instance']})"
        inst = inst_by_id.get(r["instance"])
        if inst is None:
            c.add(where, f"refers to unknown instance {r['instance']}")
            continue
        cat = cat_by_id.get(inst["category"])
        if cat is not None and r["name"] not in cat["keypoints"]:
            c.add(where, f"keypoint name not in the schema of category {cat['name']!r} "
                         f"(known: {', '.join(map(str, cat['keypoints']))})")
        if r["visibility"] not in (NOT_LABELLED, OCCLUDED, VISIBLE):
            c.add(where, f"visibility must be 0, 1 or 2, found {r['visibility']}")
        img = img_by_id.get(inst["image"])
        if img is not None and r["visibility"] != NOT_LABELLED and not (
            -0.5 <= r["u"] < img["width"] - 0.5 and -0.5 <= r["v"] < img["height"] - 0.5
        ):
            c.add(where, f"pixel ({r['u']}, {r['v']}) is outside the "
                         f"{img['width']}x{img['height']} image")
        if (r["instance"], r["name"]) in seen_pairs:
            c.add(where, "duplicate keypoint for this instance")
        seen_pairs.add((r["instance"], r["name"]))
        keypoints.append(Keypoint(r["instance"], r["name"], float(r["u"]), float(r["v"]),
                                  r["visibility"]))

    prov = data.get("provenance") or {}
    if not isinstance(prov, dict) or not isinstance(prov.get("annotator"), str):
        c.add("provenance", "must be an object with an 'annotator' string")
        prov = {}
    dataset = data.get("dataset")
    if dataset is not None and not isinstance(dataset, str):
        c.add("dataset", "must be a path string")
    if c.problems:
        raise DatasetError(path, "; ".join(p.reason for p in c.problems), c.problems)
    return KeypointFile(
        tuple(categories), tuple(images), tuple(instances), tuple(keypoints),
        Provenance(prov.get("annotator", "unknown"), str(prov.get("time", "")),
                   str(prov.get("tool", "cadon-viz"))),
        dataset,
    )


def load_keypoints(path: Path | str) -> KeypointFile:
    """Reads and validates a keypoints.json file."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(path, "keypoints file is missing")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise DatasetError(path, f"not valid JSON (line {e.lineno}, column {e.colno}): "
                                 f"{e.msg}") from None
    except UnicodeDecodeError:
        raise DatasetError(path, "not a text file") from None
    return parse_keypoints(data, path)


def save_keypoints(path: Path | str, content: KeypointFile) -> None:
    """Validates, then writes atomically (temporary file + rename)."""
    data = content.to_dict()
    parse_keypoints(data, path)  # never write a file that would not load
    atomic_write_text(Path(path), json.dumps(data, indent=1) + "\n")


def to_coco(content: KeypointFile) -> dict[str, Any]:
    """COCO keypoints dict: one annotation per instance, x = u + 0.5, y = v + 0.5."""
    categories = []
    for cat in content.categories:
        index = {n: i + 1 for i, n in enumerate(cat.keypoints)}  # COCO skeletons are 1-based
        categories.append({
            "id": cat.id, "name": cat.name, "supercategory": "object",
            "keypoints": list(cat.keypoints),
            "skeleton": [[index[a], index[b]] for a, b in cat.skeleton],
        })
    images = [
        {"id": i.id, "file_name": i.file, "width": i.width, "height": i.height,
         "scene": i.scene, "frame": i.frame}
        for i in content.images
    ]
    annotations = []
    for inst in content.instances:
        cat = content.category(inst.category)
        by_name = {k.name: k for k in content.keypoints_of(inst.id)}
        flat: list[float] = []
        xs, ys = [], []
        for name in cat.keypoints:
            k = by_name.get(name)
            if k is None or k.visibility == NOT_LABELLED:
                flat += [0, 0, 0]
            else:
                flat += [k.u + 0.5, k.v + 0.5, k.visibility]
                xs.append(k.u + 0.5)
                ys.append(k.v + 0.5)
        bbox = [min(xs), min(ys), max(xs) - min(xs), max(ys) - min(ys)] if xs else [0, 0, 0, 0]
        annotations.append({
            "id": inst.id, "image_id": inst.image, "category_id": inst.category,
            "keypoints": flat, "num_keypoints": len(xs), "bbox": bbox,
            "area": bbox[2] * bbox[3], "iscrowd": 0, "object_id": inst.object_id,
        })
    return {
        "info": {"description": "cadon-viz keypoint benchmark",
                 "annotator": content.provenance.annotator,
                 "date_created": content.provenance.time},
        "images": images, "annotations": annotations, "categories": categories,
    }
