"""``cadon-viz reconstruct``."""

from __future__ import annotations

from pathlib import Path

import tyro


def reconstruct(
    dataset: tyro.conf.Positional[Path],
    scene: str | None = None,
    force: bool = False,
    voxel_size: float = 0.004,
    masked: bool = False,
) -> int:
    """Fuses each scene's RGB-D frames into a coloured TSDF mesh (processed/fusion_mesh.ply).

    Args:
        dataset: Dataset folder in the Dense Object Nets layout.
        scene: Only this scene (default: every scene).
        force: Rebuild meshes that already exist.
        voxel_size: Voxel edge in metres.
        masked: Fuse only pixels inside the object masks.
    """
    import math

    from tqdm import tqdm

    from cadon_viz.data import Dataset, DatasetError, layout
    from cadon_viz.errors import OptionError, writable_dir
    from cadon_viz.recon.tsdf import TSDFConfig, reconstruct_scene
    from cadon_viz.stale import remove_stale_temporaries

    if not (math.isfinite(voxel_size) and voxel_size > 0):
        raise OptionError("--voxel-size", f"must be a positive number of metres, got "
                                          f"{voxel_size}")
    try:
        ds = Dataset.open(dataset)
        scenes = [ds.scene(scene)] if scene else list(ds.scenes)
    except (DatasetError, KeyError) as e:
        print(f"ERROR {e}")
        return 1
    config = TSDFConfig(voxel_size=voxel_size, masked=masked)
    todo = [s for s in scenes if force or s.mesh_path is None]
    for s in todo:  # before the first fusion; an OutputError is one ERROR line (cli)
        writable_dir(layout.default_mesh_path(s.path).parent, "")
        writable_dir(s.path, "")  # scene.yaml records the mesh
    for s in todo:  # what a killed fusion left: .fusion_mesh.<random>.ply, .scene.yaml...tmp
        mesh = layout.default_mesh_path(s.path)
        remove_stale_temporaries(mesh.parent, f".{mesh.stem}.*{mesh.suffix}")
        remove_stale_temporaries(s.path)
    failed = 0
    for s in tqdm(todo, desc="reconstruct", unit="scene"):
        try:
            reconstruct_scene(s, config)
        except DatasetError as e:
            tqdm.write(f"ERROR {e}")
            failed += 1
    print(
        f"reconstructed {len(todo) - failed} scene(s), skipped {len(scenes) - len(todo)} "
        f"already done, {failed} failed"
    )
    return 1 if failed else 0
