"""``cadon-viz import-bop`` and ``cadon-viz export-bop``."""

from __future__ import annotations

from pathlib import Path

import tyro


def import_bop(
    bop_root: tyro.conf.Positional[Path],
    out: Path,
    split: str = "test",
    scenes: list[int] | None = None,
    categories: Path | None = None,
    every: int = 1,
    max_frames: int | None = None,
    keypoints: int = 8,
    force: bool = False,
    workers: int = 2,
    quiet: bool = False,
) -> int:
    """Converts BOP scenes into multi-object scenes of the Dense Object Nets layout.

    Args:
        bop_root: The BOP dataset root (holding models/ and the split folders).
        out: The dataset folder to write the scenes into (one per BOP scene).
        split: Split folder to read (test, val, train_pbr, ...).
        scenes: Scene ids to import (default: every scene of the split).
        categories: yaml file `categories: {name: [obj ids]}`; objects it leaves out are
            distractors (default: the names of models_info.json, one category each).
        every: Keep every N-th image.
        max_frames: Then keep at most this many images per scene, evenly spread.
        keypoints: Farthest-point keypoints per object model (for `cadon-viz benchmark`).
        force: Replace output scenes that exist already.
        workers: Threads converting frames.
        quiet: No progress bar.
    """
    from cadon_viz.bop.importer import ImportOptions
    from cadon_viz.bop.importer import import_bop as run

    summary = run(bop_root, out, ImportOptions(
        split=split, scenes=tuple(scenes) if scenes else None, categories=categories,
        every=every, max_frames=max_frames, keypoints=keypoints, force=force, workers=workers,
        progress=not quiet))
    print(f"wrote {len(summary['scenes'])} scene(s), {summary['frames']} frames into {out}")
    return 0


def export_bop(
    dataset: tyro.conf.Positional[Path],
    out: Path,
    split: str = "test",
    force: bool = False,
    quiet: bool = False,
) -> int:
    """Writes a simulated dataset in BOP format (mm, row-major rotations, integer obj ids).

    Args:
        dataset: A dataset with simulated ground truth (`cadon-viz generate`).
        out: The BOP root to write (models/, camera.json, <split>/<scene_id>/).
        split: Name of the split folder.
        force: Replace scene folders that exist already.
        quiet: No progress bar.
    """
    from cadon_viz.bop.exporter import export_bop as run

    summary = run(dataset, out, split=split, force=force, progress=not quiet)
    for scene_id, name in summary["scenes"].items():
        print(f"{split}/{scene_id:06d}: {name}")
    print(f"wrote {len(summary['scenes'])} scene(s), {summary['frames']} frames, "
          f"{summary['objects']} object model(s) into {out}")
    return 0
