"""Makes a labelled benchmark by reviewing simulation proposals in the browser, by keyboard.

Starts ``cadon-label serve`` on the dataset, opens it in headless chromium and, for each
chosen frame: picks it in the Image list, presses ``i`` (the frame's simulation labels
become proposals) and then gives every proposal one decision, one key press or click
each, waiting for "Saved" every time: the journal records each decision. Writes
``OUT/review.json``: the frames, the decisions and the review rate (decisions per
minute of wall-clock time between the first and the last "Saved").

The decision rule (the panel says which proposal is selected): a proposal marked
visible whose pixel the frame's instance mask gives to another object or the background
is moved to the nearest pixel of its object when that is within ``--snap`` pixels
(a click), deleted when it is farther (``x``); every other proposal is accepted
(Enter).

    .venv/bin/cadon-viz generate --out data/cb320 --preset cans-books --seed 0 \\
        --width 320 --height 240
    .venv/bin/python labelling/review_bench.py --dataset data/cb320 --out labelling/cb320
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from test_app_support import launch_chromium  # noqa: E402
from test_label_support import LabelDriver, Server  # noqa: E402

from cadon_viz.data import Dataset  # noqa: E402
from cadon_viz.viz.cache import frame_label  # noqa: E402

SCHEMA = ROOT / "labelling" / "schemas" / "shipped.yaml"
_REVIEWING = re.compile(r"Reviewing (\S+) of #(\d+): (\d+) proposals left")


def spread(indices: list[int], n: int) -> list[int]:
    """``n`` of ``indices``, evenly spread (first and last included)."""
    picks = np.unique(np.linspace(0, len(indices) - 1, n).round().astype(int))
    return [indices[i] for i in picks]


def chosen_frames(ds: Dataset, multi: int, test: int, train: int) -> list[tuple[str, int]]:
    """Frames per multi-object scene, per held-out (test) sequence, per training sequence."""
    out = []
    for scene in ds.by_kind("multi_object"):
        out += [(scene.name, f) for f in spread(scene.indices, multi)]
    for scene in ds.by_kind("single_object"):
        n = test if scene.meta.split == "test" else train
        out += [(scene.name, f) for f in spread(scene.indices, n)]
    return out


def decide(mask: np.ndarray, object_id: int, u: float, v: float, visibility: int,
           snap: float) -> tuple[str, tuple[float, float] | None]:
    """``("accept", None)``, ``("move", (u, v))`` or ``("delete", None)`` (see above)."""
    if visibility != 2:
        return "accept", None
    col, row = int(np.floor(u + 0.5)), int(np.floor(v + 0.5))
    if mask[row, col] == object_id:
        return "accept", None
    rows, cols = np.nonzero(mask == object_id)
    if len(rows) == 0:
        return "delete", None
    d = np.hypot(cols - u, rows - v)
    i = int(np.argmin(d))
    return ("move", (float(cols[i]), float(rows[i]))) if d[i] <= snap else ("delete", None)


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
           screenshot: Path | None = None) -> dict:
    """Reviews every proposal of ``frames``; returns the decisions and their timing
    (``screenshot``: the page after the first frame's tenth decision)."""
    decisions = {"accept": 0, "move": 0, "delete": 0}
    stamps: list[float] = []
    driver.calibrate()  # canvas -> pixel map, for moves
    for scene_name, frame in frames:
        driver.choose("Image", frame_label((scene_name, frame)))
        driver.page.evaluate("() => document.activeElement.blur()")  # keys to the page
        before = driver.saved_serial()
        driver.page.keyboard.press("i")
        driver.wait_saved(before)
        mask = ds.scene(scene_name).frame(frame).instance_mask()
        while True:
            mine = {k: v for k, v in store.labels().items()
                    if (k.scene, k.frame) == (scene_name, frame) and v.annotator == "simulation"}
            if not mine:
                break
            key = selected(driver, mine, len(mine))
            label = mine[key]
            action, where = decide(mask, key.object_id, label.u, label.v, label.visibility, snap)
            before = driver.saved_serial()
            if action == "move":
                driver.click_pixel(*where)
            else:
                driver.page.keyboard.press("Enter" if action == "accept" else "x")
            driver.wait_saved(before)
            stamps.append(time.monotonic())
            decisions[action] += 1
            if screenshot is not None and len(stamps) == 10:
                time.sleep(1.0)
                driver.page.screenshot(path=str(screenshot))
    return {"decisions": decisions, "stamps": stamps}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", type=Path, required=True)
    ap.add_argument("--out", type=Path, default=ROOT / "labelling" / "cb320")
    ap.add_argument("--multi", type=int, default=3, help="frames per multi-object scene")
    ap.add_argument("--test", type=int, default=4, help="frames per held-out sequence")
    ap.add_argument("--train", type=int, default=3, help="frames per training sequence")
    ap.add_argument("--snap", type=float, default=2.0)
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
                            args.screenshot)
            browser.close()
    finally:
        server.stop()
    stamps = result.pop("stamps")
    n = sum(result["decisions"].values())
    minutes = (stamps[-1] - stamps[0]) / 60 if len(stamps) > 1 else float("nan")
    summary = {
        "frames": [list(f) for f in frames], **result,
        "reviewed": n, "review_minutes": round(minutes, 3),
        "reviewed_per_minute": round((n - 1) / minutes, 1) if n > 1 else None,
        "session_minutes": round((time.monotonic() - started) / 60, 2),
        "command": " ".join(["python", *sys.argv]),
    }
    (args.out / "review.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps({k: v for k, v in summary.items() if k != "frames"}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
