"""``cadon-viz generate``."""

from __future__ import annotations

from pathlib import Path

# the largest image side generate renders (a 4096x3072 frame is 50 MB of float buffers)
MAX_IMAGE_SIDE = 4096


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
    force: bool = False,
    train_clutter_scenes: int | None = None,
    distractor_sequences: int | None = None,
) -> int:
    """Generates a simulated dataset: a Panda-held RGB-D camera around procedural or user objects.

    Deterministic for a seed and resumable: run it again after an interruption and it continues
    where it stopped (scenes already complete are skipped). A folder generated with another
    preset, seed or size is refused unless --force is given.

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
        force: Replace the scenes of OUT that were generated with another preset, seed or
            size (they are deleted and generated again with these settings).
        train_clutter_scenes: Multi-object training scenes of the training instances only
            (split train: never benchmarked or evaluated), for within-scene pairs in
            training (`cadon-viz train --clutter.multi-object P`); default the preset's (0).
        distractor_sequences: Single-object training sequences of the distractors (the
            clutter objects alone, cycled through; their object has no category, so the
            benchmark and the clicks never start on one); default the preset's (0).
    """
    import sys

    from cadon_viz.cli import invocation
    from cadon_viz.errors import OptionError, at_least, writable_dir
    from cadon_viz.sim.presets import generate_dataset

    at_least("--workers", workers, 0)
    if train_clutter_scenes is not None:
        at_least("--train-clutter-scenes", train_clutter_scenes, 0)
    if distractor_sequences is not None:
        at_least("--distractor-sequences", distractor_sequences, 0)
    for option, side in (("--width", width), ("--height", height)):  # sizes before any work
        if side is not None:
            at_least(option, side, 8)
            if side > MAX_IMAGE_SIDE:
                raise OptionError(option, f"must be at most {MAX_IMAGE_SIDE} pixels, got {side}")
    writable_dir(out)  # a UserError is one ERROR line (cadon_viz.cli)
    try:
        summary = generate_dataset(out, preset=preset, seed=seed, width=width, height=height,
                                   meshes=meshes, categories=categories, renderer=renderer,
                                   workers=workers, force=force,
                                   train_clutter_scenes=train_clutter_scenes,
                                   distractor_sequences=distractor_sequences)
    except KeyboardInterrupt:
        print(f"\ninterrupted: every committed frame is kept; run the same command again "
              f"to resume: {invocation()}", file=sys.stderr)
        return 130
    except (ValueError, RuntimeError) as e:
        print(f"ERROR {e}")
        return 1
    print(summary_line(summary))
    return 0


def summary_line(summary: dict) -> str:
    """What a generate run did, in one line: frames written now and frames in all."""
    replaced = f", {summary['replaced']} replaced" if summary.get("replaced") else ""
    return (f"generated {summary['new_frames']} new frame(s); {summary['frames']} frame(s) in "
            f"{summary['scenes']} scene(s) under {summary['out']} ({summary['skipped']} "
            f"scene(s) already complete{replaced}, renderer {summary['renderer']})")
