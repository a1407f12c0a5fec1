"""``cadon-viz generate``."""

from __future__ import annotations

from pathlib import Path


def generate(
    out: Path,
    preset: str = "demo",
    seed: int = 0,
    width: int | None = None,
    height: int | None = None,
    meshes: Path | None = None,
    categories: Path | None = None,
    renderer: str = "auto",
    workers: int = 1,
) -> int:
    """Generates a simulated dataset: a Panda-held RGB-D camera around procedural or user objects.

    Deterministic for a seed and resumable: run it again after an interruption and it continues
    where it stopped (scenes already complete are skipped).

    Args:
        out: Output dataset folder.
        preset: demo (small, minutes on 2 cores), tiny (seconds) or cans-books (the paper's
            simulated set: 2 categories, 8 instance classes, 30 sequences, test scenes).
        seed: Random seed.
        width: Image width in pixels (default: the preset's).
        height: Image height in pixels (default: the preset's).
        meshes: Folder of user objects, one <object>/textured.obj (+ .mtl + texture) each.
        categories: Yaml mapping the user objects to categories (with --meshes).
        renderer: auto (EGL where it loads, else TinyRenderer), egl or tiny.
        workers: Processes that compute ground truth and write files while the next frame
            renders (0: all in one process).
    """
    from cadon_viz.data import DatasetError
    from cadon_viz.sim.presets import generate_dataset

    try:
        summary = generate_dataset(out, preset=preset, seed=seed, width=width, height=height,
                                   meshes=meshes, categories=categories, renderer=renderer,
                                   workers=workers)
    except (DatasetError, ValueError, RuntimeError) as e:
        print(f"ERROR {e}")
        return 1
    print(f"generated {summary['frames']} frame(s) in {summary['scenes']} scene(s) under "
          f"{summary['out']} ({summary['skipped']} scene(s) already complete, "
          f"renderer {summary['renderer']})")
    return 0
