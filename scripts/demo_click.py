"""Where the quickstart screenshot's click lands, with the plain search and the object context
at each window, without a browser.

    .venv/bin/python scripts/demo_click.py --data data/demo \
        --models checkpoints/don_demo.safetensors checkpoints/don_soft_demo.safetensors

The click is the one ``scripts/screenshots.py`` makes in the app: the centre of the object
mask of the first frame of the first test sequence (the first single-object sequence when
there is none), matched in the first two frames of the clutter scenes, the clutter frames
described at ``--clutter-scale`` times the training size. For each model, search and target
it prints what the match landed on (the dataset's instance masks, to report only); the last
line printed is the JSON.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
import tyro

from cadon_viz.data import Dataset
from cadon_viz.data.foreground import frame_above_table
from cadon_viz.eval.landing import main_object, outcome
from cadon_viz.eval.methods import load_methods
from cadon_viz.model.context import ObjectContext, clicked_object, context_match, target_context
from cadon_viz.model.query import best_match, squared_distance_image
from cadon_viz.model.scale import describe_as


def screenshot_frames(ds: Dataset) -> tuple[tuple[str, int], list[tuple[str, int]]]:
    """The screenshot's source frame and its two clutter targets, as the app orders frames."""
    keys = [(s.name, i) for s in ds for i in s.indices]
    kinds = {s.name: s.meta.kind for s in ds}
    sources = ([k for k in keys if k[0].startswith("test")]
               or [k for k in keys if kinds[k[0]] != "multi_object"])
    targets = [k for k in keys if kinds[k[0]] == "multi_object"][:2]
    if not sources or not targets:
        raise SystemExit(f"{ds.root}: needs a single-object sequence and a clutter scene")
    return sources[0], targets


@torch.no_grad()
def main(data: Path, models: list[Path], clutter_scale: float = 2.0,
         weight: float = ObjectContext().weight,
         radii: tuple[float, ...] = (0.0175, 0.0375)) -> None:
    """Prints each model's landing for the plain search and each window; see the docstring."""
    ds = Dataset.open(data)
    source_key, target_keys = screenshot_frames(ds)
    source_scene = ds.scene(source_key[0])
    clicked = main_object(source_scene)
    if clicked is None:
        raise SystemExit(f"{source_scene.path}: the source frame needs one labelled object")
    source = source_scene.frame(source_key[1])
    rows, cols = np.nonzero(np.asarray(source.mask()))
    u, v = int(cols.mean()), int(rows.mean())
    above = frame_above_table(source)
    scales = (clutter_scale,) if clutter_scale != 1 else ()
    methods = {n: m for n, m in load_methods(tuple(models), False, scales).items()
               if not scales or n.endswith(f"@clutter{clutter_scale:g}")}
    result: dict = {"source": list(source_key), "click": [u, v], "clicked": clicked.object,
                    "targets": [list(k) for k in target_keys], "landed": {}}
    scenes = [ds.scene(scene_name) for scene_name, _ in target_keys]
    frames = [scene.frame(index) for scene, (_, index) in zip(scenes, target_keys, strict=True)]
    for name, method in methods.items():
        source_desc = method.describe(np.array(source.rgb())[None])[0].float()
        query = source_desc[:, v, u]
        objects = clicked_object(source_desc, above, ObjectContext())  # the same for every r
        targets = [describe_as(method, np.array(f.rgb())[None], True)[0].float() for f in frames]
        for radius in (0.0, *radii):
            landed = []
            for scene, frame, target in zip(scenes, frames, targets, strict=True):
                if radius:
                    settings = ObjectContext(weight=weight, radius=radius)
                    mu, mv = context_match(squared_distance_image(query, target).numpy(),
                                           target_context(target, objects, settings), weight)
                else:
                    mu, mv = best_match(query, target)[0]
                objects_by_id = {o.instance_id: o for o in scene.meta.objects}
                landed.append(outcome(int(np.asarray(frame.instance_mask())[mv, mu]),
                                      objects_by_id, clicked))
            search = "plain" if not radius else f"context W {weight:g}, r {radius:g}"
            result["landed"][f"{name}, {search}"] = landed
            print(f"click on {clicked.object} -> {name}, {search}: {', '.join(landed)}")
    print(json.dumps(result))


if __name__ == "__main__":
    tyro.cli(main)
