"""Dataset presets and :func:`generate_dataset`, the entry point other stages call.

Example:
    >>> from cadon_viz.sim.presets import generate_dataset       # doctest: +SKIP
    >>> generate_dataset("data/demo", preset="demo", seed=0)     # doctest: +SKIP
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from cadon_viz.errors import at_least
from cadon_viz.geometry import intrinsics_from_fov
from cadon_viz.sim import capture, objects, settings
from cadon_viz.sim.workers import FrameWorkers
from cadon_viz.sim.world import World, WorldConfig


@dataclass(frozen=True)
class Preset:
    """Size and content of a generated dataset.

    Attributes:
        name: Preset name.
        categories: Procedural categories (ignored for user mesh sets).
        per_category: Instance classes per procedural category.
        sequences: Single-object sequences (instances are cycled through).
        frames: Frames per sequence.
        test_sequences: Extra single-object sequences marked ``split: test``: of the
            held-out instances when ``held_out`` > 0, else new views of the training ones.
            Clutter scenes (all instances) are test scenes too.
        held_out: Instance classes per category never seen in training (the last ones of
            each category): only test sequences and clutter scenes show them.
        clutter_scenes: Multi-object test scenes.
        clutter_frames: Frames per clutter scene.
        clutter_objects: Category instances per clutter scene.
        clutter_distractors: Distractors per clutter scene.
        train_clutter_scenes: Multi-object *training* scenes (``split: train``), each
            ``clutter_objects`` of the instances the training sequences show (never a
            held-out one; no distractor) in ``clutter_frames`` frames, laid out by draws
            of their own (not the test scenes'), for within-scene pairs in training
            (``--clutter.multi-object``).
        distractor_sequences: Single-object *training* sequences of the distractors (cycled
            through), so that training sees the clutter the test scenes hold, as a robot
            that captures every object it meets would; their object is marked a
            distractor (no category), so no benchmark pair or click starts on one.
        width: Image width.
        height: Image height.
        hfov_deg: Horizontal field of view.
    """

    name: str
    categories: tuple[str, ...] = ("can", "book", "mug")
    per_category: int = 4
    sequences: int = 12
    frames: int = 10
    test_sequences: int = 3
    held_out: int = 1
    clutter_scenes: int = 3
    clutter_frames: int = 8
    clutter_objects: int = 4
    clutter_distractors: int = 2
    train_clutter_scenes: int = 0
    distractor_sequences: int = 0
    width: int = 160
    height: int = 120
    hfov_deg: float = 60.0


PRESETS: dict[str, Preset] = {
    "demo": Preset("demo"),
    "tiny": Preset("tiny", categories=("can", "mug"), per_category=2, sequences=2, frames=3,
                   test_sequences=0, held_out=0,
                   clutter_scenes=1, clutter_frames=2, clutter_objects=2, clutter_distractors=1,
                   width=64, height=48),
    "cans-books": Preset("cans-books", categories=("can", "book"), per_category=5, sequences=30,
                         frames=24, test_sequences=8, clutter_scenes=10, clutter_frames=10,
                         clutter_objects=5, clutter_distractors=2, width=640, height=480),
    # two held-out instances per category: single-object test pairs include pairs between
    # two instances the network never saw (class-level pairs, as in the paper)
    "cans-books-2": Preset("cans-books-2", categories=("can", "book"), per_category=5,
                           sequences=30, frames=24, test_sequences=8, held_out=2,
                           clutter_scenes=10, clutter_frames=10, clutter_objects=5,
                           clutter_distractors=2, width=640, height=480),
}


def get_preset(name: str, width: int | None = None, height: int | None = None) -> Preset:
    """A preset by name, optionally at another resolution.

    Raises:
        ValueError: for an unknown name or a non-positive size.
    """
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; choose from {', '.join(PRESETS)}")
    preset = PRESETS[name]
    if width is not None or height is not None:
        w = width if width is not None else round((height or preset.height) * 4 / 3)
        h = height if height is not None else round(w * 3 / 4)
        if w <= 0 or h <= 0:
            raise ValueError(f"image size must be positive, got {w}x{h}")
        preset = replace(preset, width=int(w), height=int(h))
    return preset


def scene_rng(seed: int, index: int) -> np.random.Generator:
    """The random generator of scene ``index`` (independent of every other scene)."""
    return np.random.default_rng([int(seed), int(index), 0xCAD0])


def plan_dataset(preset: Preset, object_set: objects.ObjectSet, seed: int, world: World
                 ) -> list[capture.ScenePlan]:
    """Every scene of a dataset, in order: sequences, test sequences, clutter scenes, then
    the multi-object training scenes (of the training instances only), then the distractors'
    training sequences."""
    cfg = world.config
    azimuth = float(np.arctan2(cfg.robot_xy[1], cfg.robot_xy[0]))  # from object to robot
    plans = []
    groups = list(object_set.by_category().values())
    order = [g[k] for k in range(max(map(len, groups))) for g in groups if k < len(g)]
    # every category keeps at least one training object (user sets may have one per category)
    held = {id(a) for g in groups for a in g[len(g) - min(preset.held_out, len(g) - 1):]
            if min(preset.held_out, len(g) - 1) > 0}
    train_order = [a for a in order if id(a) not in held]
    test_order = [a for a in order if id(a) in held] or order
    for i in range(preset.sequences):
        asset = train_order[i % len(train_order)]
        plans.append(capture.plan_sequence(
            f"seq_{i:03d}_{asset.name}", asset, object_set, preset.frames, scene_rng(seed, i),
            cfg.table_z, azimuth))
    for i in range(preset.test_sequences):
        asset = test_order[i % len(test_order)]
        plans.append(capture.plan_sequence(
            f"test_{i:03d}_{asset.name}", asset, object_set, preset.frames,
            scene_rng(seed, 5_000 + i), cfg.table_z, azimuth, split="test"))

    def vertices_of(asset):
        return world.urdf_box(asset) if asset.is_urdf else asset.vertices

    for j in range(preset.clutter_scenes):
        plans.append(capture.plan_clutter(
            f"clutter_{j:03d}", object_set, preset.clutter_objects, preset.clutter_distractors,
            preset.clutter_frames, scene_rng(seed, 10_000 + j), cfg.table_z, azimuth,
            vertices_of))
    # the instances the training sequences show: never a held-out one
    shown = {id(train_order[i % len(train_order)]) for i in range(preset.sequences)}
    training = replace(object_set, objects=tuple(a for a in object_set.objects
                                                 if id(a) in shown), distractors=())
    for j in range(preset.train_clutter_scenes):
        plans.append(capture.plan_clutter(
            f"train_clutter_{j:03d}", training, preset.clutter_objects, 0,
            preset.clutter_frames, scene_rng(seed, 20_000 + j), cfg.table_z, azimuth,
            vertices_of, split="train"))
    if preset.distractor_sequences and not object_set.distractors:
        raise ValueError("--distractor-sequences needs distractors; this object set has none")
    for j in range(preset.distractor_sequences):
        asset = object_set.distractors[j % len(object_set.distractors)]
        plans.append(capture.plan_sequence(
            f"seq_distractor_{j:03d}_{asset.name}", asset, object_set, preset.frames,
            scene_rng(seed, 30_000 + j), cfg.table_z, azimuth, vertices=vertices_of(asset)))
    return plans


def generate_dataset(
    out: Path | str,
    preset: str = "demo",
    seed: int = 0,
    width: int | None = None,
    height: int | None = None,
    meshes: Path | str | None = None,
    categories: Path | str | None = None,
    renderer: str = "auto",
    progress: bool | Callable[[int, int], None] = True,
    workers: int = 1,
    force: bool = False,
    train_clutter_scenes: int | None = None,
    distractor_sequences: int | None = None,
) -> dict[str, Any]:
    """Generates (or resumes) a simulated dataset in the Dense Object Nets layout.

    Args:
        out: Dataset folder; scenes already complete are skipped, partial ones resumed.
        preset: Preset name (see :data:`PRESETS`).
        seed: Random seed; the same seed gives byte-identical images.
        width: Image width (default: the preset's).
        height: Image height (default: the preset's).
        meshes: User object folder (YCB layout); needs ``categories``.
        categories: Categories yaml of a user object set.
        renderer: ``auto``, ``egl`` or ``tiny``.
        progress: Show a tqdm bar (True), stay silent (False), or call
            ``progress(done, total)`` after each frame.
        workers: Processes that compute ground truth and write files while the next
            frame renders (0: in the render loop).
        force: Replace the scenes of ``out`` that were generated with other settings
            (without it, such scenes stop the run before anything is written).
        train_clutter_scenes: Multi-object training scenes (default: the preset's, 0 for
            every preset); adding some to a generated folder leaves its other scenes as
            they are.
        distractor_sequences: Training sequences of the distractors (default: the preset's,
            0 for every preset); like ``train_clutter_scenes``, added after every other
            scene, which stays as it was.

    Returns:
        Summary: ``scenes``, ``frames`` (in the dataset), ``new_frames`` (written by this
        run), ``skipped`` (complete scenes), ``replaced`` (scene folders removed by
        ``force``) and ``renderer``.

    Raises:
        DatasetError: for a missing mesh folder or a malformed categories file.
        ValueError: for an unknown preset or bad sizes (an OptionError naming ``--out``
            for a folder generated with other settings).
    """
    p = get_preset(preset, width, height)
    if train_clutter_scenes is not None:
        at_least("--train-clutter-scenes", train_clutter_scenes, 0)
        p = replace(p, train_clutter_scenes=int(train_clutter_scenes))
    if distractor_sequences is not None:
        at_least("--distractor-sequences", distractor_sequences, 0)
        p = replace(p, distractor_sequences=int(distractor_sequences))
    if (meshes is None) != (categories is None):
        raise ValueError("--meshes and --categories go together")
    out = Path(out)
    K = intrinsics_from_fov(p.width, p.height, p.hfov_deg)
    camera = capture.CameraSpec(K, p.width, p.height)
    extra = {"generator": {"preset": p.name, "seed": int(seed), "width": p.width,
                           "height": p.height}}
    if meshes is not None:
        extra["generator"]["meshes"] = str(meshes)
    replaced = settings.check_or_replace(out, extra["generator"], force)
    with tempfile.TemporaryDirectory(prefix="cadon-sim-") as cache, \
            World(WorldConfig(), renderer) as world, \
            FrameWorkers(workers, world.config) as pool:
        if meshes is not None:
            object_set = objects.mesh_set(Path(meshes), Path(categories))
        else:
            object_set = objects.procedural_set(Path(cache), p.categories, p.per_category)
        plans = plan_dataset(p, object_set, seed, world)
        total = sum(plan.frames for plan in plans)
        bar, callback = None, None
        if progress is True:
            from tqdm import tqdm

            bar = tqdm(total=total, desc="generate", unit="frame")
            callback = bar.update
        elif callable(progress):
            counter = {"n": 0}

            def callback(n: int = 1) -> None:
                counter["n"] += n
                progress(counter["n"], total)

        frames = new = skipped = 0
        try:
            for plan in plans:
                scene_dir = out / plan.name
                before = capture.committed_frames(scene_dir)
                if capture.scene_complete(scene_dir):
                    skipped += 1
                    if callback:
                        callback(plan.frames)
                    frames += before
                    continue
                n = capture.capture_scene(world, plan, object_set, scene_dir, camera, extra,
                                          on_frame=(lambda: callback(1)) if callback else None,
                                          workers=pool)
                if callback and n < plan.frames:
                    callback(plan.frames - n)  # unreachable viewpoints
                frames += n
                new += max(0, n - before)
        finally:
            if bar is not None:
                bar.close()
        return {"scenes": len(plans), "frames": frames, "new_frames": new, "skipped": skipped,
                "replaced": replaced, "renderer": world.renderer, "out": str(out)}
