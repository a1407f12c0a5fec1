"""Makes a labelled benchmark by reviewing simulation proposals in the browser, by keyboard.

Starts ``cadon-label serve`` on the dataset, opens it in headless chromium and, for each
chosen frame: picks it in the Image list, presses ``i`` (the frame's simulation labels
become proposals) and then gives every proposal one decision, one key press or click
each, waiting for "Saved" every time: the journal records each decision. Writes
``OUT/review.json``: the frames, the decisions (how many accepted, moved, deleted, and
why), every proposal that was not accepted, and the review rate (decisions per minute of
wall-clock time between the first and the last "Saved").

Where the decisions come from (the panel says which proposal is selected):

- ``--audit FILE``: verdicts given by eye before the review, for a random sample of the
  proposals (scripts/crops.py ``audit`` draws it and shows each one enlarged):
  ``accept``, ``delete`` or ``[u, v]`` (move there). They are given like any other
  decision, and take precedence over the rules below.
- mask rule: a proposal marked visible whose pixel the frame's instance mask gives to
  another object or the background is moved to the nearest pixel of its object when that
  is within ``--snap`` pixels (a click), deleted when it is farther (``x``).
- surface rule: a proposal marked visible whose pixel is its object's but shows a surface
  more than ``--surface-mm`` from the keypoint (depth image against the keypoint's depth:
  a grazing point on the object's outline, whose pixel shows another part of the
  surface) is deleted (``x``).
- everything else is accepted (Enter).

    .venv/bin/cadon-viz generate --out data/cb320 --preset cans-books --seed 0 \\
        --width 320 --height 240
    .venv/bin/python scripts/review_bench.py --dataset data/cb320 --out labelling/cb320 \\
        --audit labelling/cb320_audit.yaml
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path

import numpy as np

from cadon_viz.data import Dataset
from cadon_viz.eval.benchmark import read_sim_keypoints
from cadon_viz.testing import LabelDriver, Server, launch_chromium
from cadon_viz.viz.cache import frame_label

ROOT = Path(__file__).resolve().parents[1]

SCHEMA = ROOT / "labelling" / "schemas" / "shipped.yaml"
_REVIEWING = re.compile(r"Reviewing (\S+) of #(\d+): (\d+) proposals left")


def spread(indices: list[int], n: int) -> list[int]:
    """``n`` of ``indices``, evenly spread (first and last included)."""
    picks = np.unique(np.linspace(0, len(indices) - 1, n).round().astype(int))
    return [indices[i] for i in picks]


def chosen_frames(ds: Dataset, multi: int, test: int, train: int) -> list[tuple[str, int]]:
    """Frames per multi-object scene, per held-out (test) sequence, per training sequence."""
    out = []
    for scene in ds.evaluation_clutter():
        out += [(scene.name, f) for f in spread(scene.indices, multi)]
    for scene in ds.by_kind("single_object"):
        n = test if scene.meta.split == "test" else train
        out += [(scene.name, f) for f in spread(scene.indices, n)]
    return out


def decide(mask: np.ndarray, object_id: int, u: float, v: float, visibility: int,
           snap: float, depth: np.ndarray | None = None, z: float | None = None,
           surface_m: float = float("inf")) -> tuple[str, tuple[float, float] | None, str]:
    """``(action, where, rule)``: ``("accept", None, "rule")``, ``("move", (u, v), "mask")``
    or ``("delete", None, "mask" | "surface")`` (see above)."""
    if visibility != 2:
        return "accept", None, "rule"
    col, row = int(np.floor(u + 0.5)), int(np.floor(v + 0.5))
    if mask[row, col] == object_id:
        if depth is not None and z is not None and abs(float(depth[row, col]) - z) > surface_m:
            return "delete", None, "surface"
        return "accept", None, "rule"
    rows, cols = np.nonzero(mask == object_id)
    if len(rows) == 0:
        return "delete", None, "mask"
    d = np.hypot(cols - u, rows - v)
    i = int(np.argmin(d))
    if d[i] <= snap:
        return "move", (float(cols[i]), float(rows[i])), "mask"
    return "delete", None, "mask"


def load_audit(path: Path | None) -> dict:
    """``(scene, frame, object_id, name) -> verdict`` of an audit file (see above)."""
    if path is None:
        return {}
    import yaml

    out = {}
    for row in yaml.safe_load(path.read_text())["verdicts"]:
        verdict = row["verdict"]
        if not (verdict in ("accept", "delete") or
                (isinstance(verdict, list) and len(verdict) == 2)):
            raise ValueError(f"{path}: bad verdict {verdict!r} for {row}")
        out[(row["scene"], int(row["frame"]), int(row["object_id"]), row["name"])] = verdict
    return out


def selected(driver: LabelDriver, mine: dict, left: int, timeout: float = 30.0):
    """The proposal the panel says it is reviewing, once it counts ``left`` on this frame
    (the panel updates the line just after "Saved")."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for name, oid, n in _REVIEWING.findall(driver.text()):
            key = next((k for k in mine if (k.name, k.object_id) == (name, int(oid))), None)
            if key is not None and int(n) == left:
                return key
        time.sleep(0.02)
    raise TimeoutError(f"the panel names no proposal of this frame: {driver.text()[-300:]}")


def review(driver: LabelDriver, ds: Dataset, store, frames, snap: float,
           screenshot: Path | None = None, audit: dict | None = None,
           surface_m: float = float("inf")) -> dict:
    """Reviews every proposal of ``frames``; returns the decisions and their timing
    (``screenshot``: the page after the first frame's tenth decision)."""
    audit = audit or {}
    decisions = {a: {"rule": 0, "mask": 0, "surface": 0, "eye": 0}
                 for a in ("accept", "move", "delete")}
    changed: list[dict] = []
    stamps: list[float] = []
    driver.calibrate()  # canvas -> pixel map, for moves
    for scene_name, frame in frames:
        driver.choose("Image", frame_label((scene_name, frame)))
        driver.page.evaluate("() => document.activeElement.blur()")  # keys to the page
        before = driver.saved_serial()
        driver.page.keyboard.press("i")
        driver.wait_saved(before)
        scene = ds.scene(scene_name)
        fr = scene.frame(frame)
        mask, depth = fr.instance_mask(), fr.depth()
        truth = read_sim_keypoints(scene)
        per = {int(k): v for k, v in (truth.get("frames") or {}).items()}.get(frame) or {}
        per = {int(k): v for k, v in per.items()}
        while True:
            mine = {k: v for k, v in store.labels().items()
                    if (k.scene, k.frame) == (scene_name, frame) and v.annotator == "simulation"}
            if not mine:
                break
            key = selected(driver, mine, len(mine))
            label = mine[key]
            verdict = audit.get((key.scene, key.frame, key.object_id, key.name))
            if verdict is not None:
                action = verdict if isinstance(verdict, str) else "move"
                where = None if isinstance(verdict, str) else (float(verdict[0]),
                                                               float(verdict[1]))
                why = "eye"
            else:
                z = (per.get(key.object_id) or {}).get(key.name, [None] * 3)[2]
                action, where, why = decide(mask, key.object_id, label.u, label.v,
                                            label.visibility, snap, depth, z, surface_m)
            before = driver.saved_serial()
            if action == "move":
                driver.click_pixel(*where)
            else:
                driver.page.keyboard.press("Enter" if action == "accept" else "x")
            driver.wait_saved(before)
            stamps.append(time.monotonic())
            decisions[action][why] += 1
            if action != "accept" or why == "eye":
                changed.append({"key": [key.scene, key.frame, key.object_id, key.name],
                                "proposal": [round(label.u, 2), round(label.v, 2)],
                                "visibility": label.visibility, "decision": action,
                                "to": list(where) if where else None, "by": why})
            if screenshot is not None and len(stamps) == 10:
                time.sleep(1.0)
                driver.page.screenshot(path=str(screenshot))
    decisions = {a: {k: n for k, n in d.items() if n} for a, d in decisions.items()}
    return {"decisions": decisions, "stamps": stamps, "not_rule_accepted": changed}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", type=Path, required=True)
    ap.add_argument("--out", type=Path, default=ROOT / "labelling" / "cb320")
    ap.add_argument("--multi", type=int, default=4, help="frames per multi-object scene")
    ap.add_argument("--test", type=int, default=12, help="frames per held-out sequence")
    ap.add_argument("--train", type=int, default=9, help="frames per training sequence")
    ap.add_argument("--snap", type=float, default=2.0)
    ap.add_argument("--surface-mm", type=float, default=8.0)
    ap.add_argument("--audit", type=Path, default=None, help="verdicts by eye (YAML)")
    ap.add_argument("--annotator", default="reviewer")
    ap.add_argument("--limit", type=int, default=0, help="review only the first N frames")
    ap.add_argument("--screenshot", type=Path, default=None,
                    help="save the page after the tenth decision")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    from cadon_viz.label.store import LabelStore

    ds = Dataset.open(args.dataset)
    frames = chosen_frames(ds, args.multi, args.test, args.train)
    frames = frames[:args.limit] if args.limit else frames
    server = Server(args.dataset, SCHEMA, args.out, annotator=args.annotator)
    started = time.monotonic()
    try:
        with sync_playwright() as p:
            browser = launch_chromium(p)
            driver = LabelDriver(browser, server.url)
            result = review(driver, ds, LabelStore(args.out), frames, args.snap,
                            args.screenshot, load_audit(args.audit), args.surface_mm / 1000)
            browser.close()
    finally:
        server.stop()
    stamps = result.pop("stamps")
    n = sum(sum(d.values()) for d in result["decisions"].values())
    minutes = (stamps[-1] - stamps[0]) / 60 if len(stamps) > 1 else float("nan")
    summary = {
        "frames": [list(f) for f in frames], **result,
        "reviewed": n, "review_minutes": round(minutes, 3),
        "reviewed_per_minute": round((n - 1) / minutes, 1) if n > 1 else None,
        "session_minutes": round((time.monotonic() - started) / 60, 2),
        "command": " ".join(["python", *sys.argv]),
    }
    (args.out / "review.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps({k: v for k, v in summary.items()
                      if k not in ("frames", "not_rule_accepted")}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
