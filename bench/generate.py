"""Frames/s of the whole simulated capture pipeline against the bare renderer, in one run.

Usage: ``python bench/generate.py [--width 640 --height 480 --frames 20]``.

Both measurements use the same scene (one procedural can on the table) and the
same camera poses. *bare* is the ``getCameraImage`` calls alone; *pipeline* is
:func:`cadon_viz.sim.capture.capture_scene` end to end: world reset, object
loading, inverse kinematics, rendering, ground truth (instance ids, canonical
coordinates, keypoints) and every file written through ``SceneWriter``. The last
line of stdout is one JSON object.
"""

from __future__ import annotations

import json
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

import tyro


@dataclass(frozen=True)
class GenerateBenchConfig:
    """Options of the capture benchmark."""

    width: int = 640
    """Image width (pixels)."""
    height: int = 480
    """Image height (pixels)."""
    frames: int = 20
    """Frames of the sequence."""
    rounds: int = 7
    """Interleaved bare/pipeline rounds (the ratio is their median)."""
    renderer: Literal["auto", "egl", "tiny"] = "auto"
    """PyBullet renderer."""
    workers: int = 1
    """Ground-truth/writer processes, as generate --workers."""
    out_dir: str | None = None
    """Where the pipeline writes (default: a temporary folder)."""


def main() -> None:
    args = tyro.cli(GenerateBenchConfig, description=__doc__.splitlines()[0])

    import numpy as np

    from cadon_viz.geometry import intrinsics_from_fov
    from cadon_viz.sim import capture, objects
    from cadon_viz.sim.presets import scene_rng
    from cadon_viz.sim.workers import FrameWorkers
    from cadon_viz.sim.world import World

    K = intrinsics_from_fov(args.width, args.height, 60.0)
    camera = capture.CameraSpec(K, args.width, args.height)
    # The worker process starts once per run, as in ``cadon-viz generate`` (like the World).
    with tempfile.TemporaryDirectory(dir=args.out_dir) as tmp, \
            World(renderer=args.renderer) as world, \
            FrameWorkers(args.workers, world.config) as workers:
        object_set = objects.procedural_set(Path(tmp) / "assets", ("can",), 1,
                                            distractors=False)
        plan = capture.plan_sequence("bench", object_set.objects[0], object_set, args.frames,
                                     scene_rng(0, 0), world.config.table_z, np.pi)
        # the poses the pipeline will use, so both renders see the same images
        world.reset(plan.table_rgba)
        for p in plan.placements:
            world.add_object(p.asset, p.T_world_object)
        views = [v for v in map(world.reach, plan.candidates) if v is not None][:args.frames]
        world.render(views[0][0], K, args.width, args.height, plan.light)  # warm up
        plan = replace(plan, frames=len(views))

        def bare() -> float:
            total = 0.0
            for T, q in views:
                world.set_arm(q)  # the arm as the pipeline poses it (not timed)
                start = time.perf_counter()
                world.render(T, K, args.width, args.height, plan.light)
                total += time.perf_counter() - start
            return total

        def pipeline(i: int) -> float:
            start = time.perf_counter()
            capture.capture_scene(world, plan, object_set, Path(tmp) / f"scene_{i}", camera,
                                  workers=workers)
            return time.perf_counter() - start

        # Interleaved rounds. This machine's speed drifts by up to 30 % over seconds, so the
        # ratio is the median of each round's pipeline time over the bare render measured
        # just before it; the frame rates are the best of each.
        bare_s, pipe_s = [], []
        for i in range(args.rounds):
            bare_s.append(bare())
            pipe_s.append(pipeline(i))
        n = len(views)
        ratios = [p / b for p, b in zip(pipe_s, bare_s, strict=True)]
        ratio = float(np.median(ratios))
        t_bare, t_pipe = min(bare_s), min(pipe_s)
        print(f"renderer {world.renderer}, {args.width}x{args.height}, {n} frames")
        print(f"bare render: {n / t_bare:6.2f} frames/s ({1000 * t_bare / n:.1f} ms/frame)")
        print(f"pipeline:    {n / t_pipe:6.2f} frames/s ({1000 * t_pipe / n:.1f} ms/frame)")
        print("pipeline / bare render per round: " + " ".join(f"{r:.3f}" for r in ratios))
        print(f"pipeline / bare render (median): {ratio:.3f}")
        renderer = world.renderer
    print(json.dumps({
        "pipeline_over_render": round(ratio, 3),
        "frames_per_s": round(n / t_pipe, 2),
        "render_frames_per_s": round(n / t_bare, 2),
        "width": args.width, "height": args.height, "frames": n, "renderer": renderer,
        "workers": args.workers,
    }))


if __name__ == "__main__":
    main()
