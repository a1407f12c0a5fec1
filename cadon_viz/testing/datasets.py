"""Small datasets for the app: sphere sequences with TSDF meshes, and a graph over them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cadon_viz.data import layout
from cadon_viz.data.files import atomic_write_yaml
from cadon_viz.data.scene import Dataset, ObjectInfo, SceneMeta
from cadon_viz.testing.spheres import write_sphere_scene

CATEGORIES = ("ball", "orb")


def make_dataset(
    root: Path, n_scenes: int = 3, width: int = 160, height: int = 120, n_frames: int = 6,
    mesh: bool = True, voxel_size: float = 0.01,
) -> Dataset:
    """Sphere sequences of alternating categories on a floor, with TSDF meshes."""
    from cadon_viz.recon.tsdf import TSDFConfig, reconstruct_scene

    root = Path(root)
    for i in range(n_scenes):
        scene_dir = root / f"seq_{i:02d}"
        write_sphere_scene(scene_dir, n_frames=n_frames, width=width, height=height,
                           radius=0.08 + 0.015 * i, floor_z=-0.12)
        cat = CATEGORIES[i % len(CATEGORIES)]
        meta = SceneMeta(objects=(ObjectInfo(1, f"{cat}_{i}", cat),))
        atomic_write_yaml(layout.scene_meta_path(scene_dir), meta.to_dict())
    ds = Dataset.open(root)
    if mesh:
        for scene in ds:
            reconstruct_scene(scene, TSDFConfig(voxel_size=voxel_size))
    return Dataset.open(root)


def make_graph(ds: Dataset):
    """A similarity graph over the dataset's scenes from raw downscaled-pixel features."""
    import cv2

    from cadon_viz.graph.similarity import GraphConfig, build_similarity_graph

    feats, seq = [], []
    for i, scene in enumerate(ds):
        for frame in scene.frames:
            rgb = np.where(frame.mask()[..., None], frame.rgb(), 0)
            feats.append(cv2.resize(rgb, (8, 6), interpolation=cv2.INTER_AREA).ravel() / 255.0)
            seq.append(i)
    labels = [s.meta.objects[0].category for s in ds]
    objects = [s.meta.objects[0].object for s in ds]
    config = GraphConfig(n_local=2, n_global=4, local_iters=5, global_sample_iters=5)
    return build_similarity_graph(np.asarray(feats, np.float32), np.asarray(seq),
                                  names=[s.name for s in ds], labels=labels, objects=objects,
                                  config=config, featuriser="raw")
