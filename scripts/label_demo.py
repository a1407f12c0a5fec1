"""Hand-labels the demo benchmark through the browser, with the labelling tool itself.

Starts ``cadon-label serve``, opens it in headless chromium and, for every keypoint of
labelling/demo_clicks.yaml (positions decided by a person looking at the images), chooses
the image, the object and the keypoint name in the control panel and clicks the pixel on
the canvas, waiting for "Saved" each time. Then exports keypoints.json and compares the
labels with the simulated ground truth (mean / median / max pixel distance).

    .venv/bin/cadon-viz generate --out /tmp/demo --preset demo --seed 0
    .venv/bin/python scripts/label_demo.py --dataset /tmp/demo

Options: --out (labelling/demo), --corrections (a second pass), --annotator, --kinds,
--screenshot PATH (the panel after the last image), --review SCENE:FRAME (also import
that frame's simulation labels in the browser for review, into OUT-review/).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import yaml

from cadon_viz.cli import label_main
from cadon_viz.data import Dataset
from cadon_viz.label.frame import labelable_objects, object_title
from cadon_viz.label.schema import load_schema
from cadon_viz.label.simulation import sim_labels
from cadon_viz.label.store import LabelStore
from cadon_viz.testing import LabelDriver, Server, launch_chromium
from cadon_viz.viz.cache import frame_label

ROOT = Path(__file__).resolve().parents[1]

SCHEMA = ROOT / "labelling" / "schemas" / "shipped.yaml"


def target(driver: LabelDriver, title: str, object_id: int, name: str) -> None:
    """Chooses object and keypoint name, until the panel says the next click places them
    (a dropdown may still be settling after the image changed)."""
    want = f"places / moves {name} of #{object_id}"
    for _ in range(5):
        driver.choose("Object", title)
        driver.choose("Keypoint", name)
        try:
            driver.wait_text(want, timeout=5)
            return
        except Exception:  # noqa: BLE001 - playwright's timeout: choose again
            time.sleep(0.5)
    raise RuntimeError(f"the panel never selected {name} of #{object_id}")


def label_all(driver: LabelDriver, dataset: Dataset, schema, clicks: dict) -> int:
    """Clicks every keypoint of ``clicks``; returns how many were saved."""
    n = 0
    driver.calibrate()
    for scene_name, frames in clicks.items():
        scene = dataset.scene(scene_name)
        titles = {o.instance_id: object_title(o) for o in labelable_objects(scene, schema)}
        for frame, objects in frames.items():
            driver.choose("Image", frame_label((scene_name, int(frame))))
            for object_id, keypoints in objects.items():
                for name, where in keypoints.items():
                    target(driver, titles[int(object_id)], int(object_id), name)
                    if where == "delete":
                        driver.edit("Delete")
                        print(f"deleted {scene_name}/{frame} #{object_id} {name}")
                        continue
                    driver.place(float(where[0]), float(where[1]))
                    if len(where) > 2 and where[2] == "occluded":
                        driver.edit("Toggle occluded")
                    n += 1
                    print(f"saved {scene_name}/{frame} #{object_id} {name} at {where[:2]}")
    return n


def compare(labels: dict, dataset: Dataset, schema) -> dict:
    """Pixel distance of each label to the simulated keypoint of the same name."""
    rows = []
    cache: dict = {}
    for key, label in sorted(labels.items()):
        image = (key.scene, key.frame)
        if image not in cache:
            cache[image] = sim_labels(dataset.scene(key.scene), key.frame, schema)
        truth = cache[image].get(key)
        if truth is None:
            rows.append({"key": f"{key.scene}/{key.frame} #{key.object_id} {key.name}",
                         "distance": None})
            continue
        rows.append({"key": f"{key.scene}/{key.frame} #{key.object_id} {key.name}",
                     "label": [label.u, label.v], "simulation": [truth.u, truth.v],
                     "sim_visible": truth.visibility == 2,
                     "distance": round(math.hypot(label.u - truth.u, label.v - truth.v), 2)})
    d = sorted(r["distance"] for r in rows if r["distance"] is not None)
    summary = {"keypoints": len(rows), "compared": len(d),
               "mean_px": round(sum(d) / len(d), 2) if d else None,
               "median_px": d[len(d) // 2] if d else None, "max_px": d[-1] if d else None,
               "within_2px": sum(x <= 2 for x in d), "within_5px": sum(x <= 5 for x in d)}
    return {"summary": summary, "keypoints": rows}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--dataset", type=Path, default=Path("/tmp/demo"))
    p.add_argument("--clicks", type=Path, default=ROOT / "labelling" / "demo_clicks.yaml")
    p.add_argument("--corrections", type=Path,
                   default=ROOT / "labelling" / "demo_corrections.yaml",
                   help="second pass after comparing with the simulation (same format; "
                        "'delete' removes a label)")
    p.add_argument("--out", type=Path, default=ROOT / "labelling" / "demo")
    p.add_argument("--annotator", default="reviewer")
    p.add_argument("--screenshot", type=Path, default=None)
    p.add_argument("--review", default=None, help="SCENE:FRAME to import sim labels for")
    p.add_argument("--kinds", default="multi_object", choices=["all", "multi_object",
                                                               "single_object"],
                   help="images the served tool lists (all: the clicks include "
                        "single-object sequences)")
    args = p.parse_args()
    dataset, schema = Dataset.open(args.dataset), load_schema(SCHEMA)
    clicks = yaml.safe_load(args.clicks.read_text())
    from playwright.sync_api import sync_playwright

    server = Server(args.dataset, SCHEMA, args.out, annotator=args.annotator, kinds=args.kinds)
    try:
        with sync_playwright() as pw:
            browser = launch_chromium(pw)
            driver = LabelDriver(browser, server.url)
            n = label_all(driver, dataset, schema, clicks)
            first = compare(LabelStore(args.out).labels(), dataset, schema)
            (args.out / "comparison_first_pass.json").write_text(
                json.dumps(first, indent=1) + "\n")
            print("first pass:", json.dumps(first["summary"]))
            if args.corrections and args.corrections.is_file():
                label_all(driver, dataset, schema, yaml.safe_load(args.corrections.read_text()))
            if args.screenshot is not None:
                time.sleep(1.0)
                driver.page.screenshot(path=str(args.screenshot))
            driver.close()
            browser.close()
    finally:
        server.stop()
    if args.review:
        review(args, dataset)
    print(f"placed {n} keypoints by clicking")
    if label_main_code("export", str(args.out / "keypoints.json")) != 0:
        return 1
    result = compare(LabelStore(args.out).labels(), dataset, schema)
    (args.out / "comparison.json").write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result["summary"]))
    return 0


def review(args, dataset: Dataset) -> None:
    """Imports one frame's simulation labels in the browser and screenshots them."""
    from playwright.sync_api import sync_playwright

    scene, frame = args.review.split(":")
    out = args.out.parent / f"{args.out.name}-review"
    server = Server(args.dataset, SCHEMA, out, annotator=args.annotator, kinds="multi_object")
    try:
        with sync_playwright() as pw:
            browser = launch_chromium(pw)
            driver = LabelDriver(browser, server.url)
            driver.choose("Image", frame_label((scene, int(frame))))
            driver.edit("Import simulation labels")
            time.sleep(1.0)
            driver.page.screenshot(path=str(out / f"review_{scene}_{int(frame)}.png"))
            driver.close()
            browser.close()
    finally:
        server.stop()


def label_main_code(*argv: str) -> int:
    try:
        label_main(list(argv))
    except SystemExit as e:
        return int(e.code or 0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
