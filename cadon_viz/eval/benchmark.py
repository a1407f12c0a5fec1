"""``cadon-viz benchmark``: a keypoints.json from simulated ground truth.

Query images are frames of the *test-split* single-object sequences (held-out
instances; every single-object sequence when a dataset has no split), targets
those sequences and the multi-object scenes of the test split (every multi-object scene
when a dataset has no split; multi-object *training* scenes never). Keypoints come from each scene's
``processed/ground_truth/keypoints.yaml`` (see :mod:`cadon_viz.sim.capture`):
visible ones get visibility 2, projected inside the image but hidden 1, outside
the image none.
"""

from __future__ import annotations

from pathlib import Path

from cadon_viz.data import layout
from cadon_viz.data.errors import DatasetError
from cadon_viz.data.keypoints import (
    OCCLUDED,
    VISIBLE,
    Category,
    ImageRecord,
    Instance,
    Keypoint,
    KeypointFile,
    Provenance,
    now_iso,
)
from cadon_viz.data.scene import Dataset, Scene, evenly_spaced
from cadon_viz.data.scene_files import read_projected_keypoints


def read_sim_keypoints(scene: Scene) -> dict:
    """The simulator's projected keypoints of ``scene`` (:func:`read_projected_keypoints`)."""
    return read_projected_keypoints(layout.projected_keypoints_path(scene.path))


def benchmark_scenes(dataset: Dataset) -> tuple[list[Scene], list[Scene]]:
    """(query sequences, multi-object scenes) that have simulated keypoints."""
    def has_truth(s: Scene) -> bool:
        return layout.projected_keypoints_path(s.path).is_file()

    singles = [s for s in dataset.by_kind("single_object") if has_truth(s)]
    test = [s for s in singles if s.meta.split == "test"]
    multi = [s for s in dataset.evaluation_clutter() if has_truth(s)]  # not training scenes
    return (test or singles), multi


def build_benchmark(dataset: Dataset, frames_per_scene: int = 4) -> KeypointFile:
    """Keypoint file over evenly spread frames of the benchmark scenes."""
    queries, multi = benchmark_scenes(dataset)
    if not queries or not multi:
        raise DatasetError(dataset.root, "a benchmark needs single-object sequences and "
                                         "multi-object scenes with simulated keypoints "
                                         "(generate the dataset with `cadon-viz generate`)")
    names: dict[str, tuple[str, ...]] = {}
    images, instances, keypoints = [], [], []
    for scene in queries + multi:
        truth = read_sim_keypoints(scene)
        for cat, kps in (truth.get("categories") or {}).items():
            if names.setdefault(cat, tuple(kps)) != tuple(kps):
                raise DatasetError(layout.projected_keypoints_path(scene.path),
                                   f"category {cat!r} has other keypoints than in other scenes")
        labels = {int(k): v for k, v in (truth.get("instances") or {}).items()}
        frames = {int(k): v for k, v in (truth.get("frames") or {}).items()}
        _, width, height = scene.camera
        for index in evenly_spaced(sorted(frames), frames_per_scene):
            image_id = len(images) + 1
            images.append(ImageRecord(
                image_id, scene.name, index,
                str(layout.rgb_path(scene.path, index).relative_to(dataset.root)),
                width, height, scene.meta.kind))
            for instance_id, per_kp in (frames[index] or {}).items():
                label = labels.get(int(instance_id), {})
                if label.get("category") not in names:
                    continue
                inst = Instance(len(instances) + 1, image_id, 0, int(instance_id),
                                label.get("object"))
                placed = []
                for name, (u, v, _z, visible) in per_kp.items():
                    if not (-0.5 <= u < width - 0.5 and -0.5 <= v < height - 0.5):
                        continue
                    placed.append(Keypoint(inst.id, name, float(u), float(v),
                                           VISIBLE if visible else OCCLUDED))
                if placed:
                    instances.append((inst, label["category"]))
                    keypoints += placed
    categories = tuple(Category(i + 1, n, kps) for i, (n, kps) in enumerate(sorted(names.items())))
    cat_id = {c.name: c.id for c in categories}
    return KeypointFile(
        categories, tuple(images),
        tuple(Instance(i.id, i.image, cat_id[c], i.object_id, i.object) for i, c in instances),
        tuple(keypoints),
        Provenance("simulation", now_iso(), "cadon-viz benchmark"),
        str(Path(dataset.root).resolve()),
    )
