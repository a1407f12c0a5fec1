"""Documentation figures of the simulated data: ``docs/images/sim_*.png``.

Run ``python -m cadon_viz.sim.figures [OUT_DIR]``. It generates the demo preset
at 320x240 into a temporary folder and, per category, saves the frame with the
most visible keypoints as RGB, instance mask and keypoint overlay, plus one
clutter scene.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

from cadon_viz.data import Dataset, layout
from cadon_viz.data.files import read_yaml
from cadon_viz.data.scene_files import write_png

_PALETTE = np.array([[0, 0, 0], [230, 25, 75], [60, 180, 75], [255, 225, 25], [0, 130, 200],
                     [245, 130, 48], [145, 30, 180], [70, 240, 240], [240, 50, 230],
                     [210, 245, 60]], dtype=np.uint8)


def colour_instances(ids: np.ndarray) -> np.ndarray:
    """Instance ids to colours (0 = black)."""
    return _PALETTE[np.where(ids > 0, (ids - 1) % (len(_PALETTE) - 1) + 1, 0)]


def keypoint_overlay(rgb: np.ndarray, frame_keypoints: dict, scale: int = 2) -> np.ndarray:
    """Draws keypoints: filled green = visible, red ring = hidden; labels the visible ones."""
    big = cv2.resize(rgb, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
    bgr = cv2.cvtColor(big, cv2.COLOR_RGB2BGR)
    for kps in frame_keypoints.values():
        for name, (u, v, _z, visible) in kps.items():
            c = (int(round((u + 0.5) * scale - 0.5)), int(round((v + 0.5) * scale - 0.5)))
            if visible:
                cv2.circle(bgr, c, 5, (40, 220, 40), -1, cv2.LINE_AA)
                cv2.putText(bgr, name, (c[0] + 6, c[1] - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                            (255, 255, 255), 1, cv2.LINE_AA)
            else:
                cv2.circle(bgr, c, 4, (40, 40, 230), 1, cv2.LINE_AA)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def _best_frame(scene) -> tuple[int, dict]:
    frames = read_yaml(layout.projected_keypoints_path(scene.path))["frames"]

    def score(i):
        kps = frames[i]
        return sum(v[3] for inst in kps.values() for v in inst.values())

    best = max(sorted(frames), key=score)
    return best, frames[best]


def make_figures(out_dir: Path, seed: int = 0) -> list[Path]:
    """Writes the figures into ``out_dir``; returns their paths."""
    from cadon_viz.sim.presets import generate_dataset

    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    with tempfile.TemporaryDirectory() as tmp:
        generate_dataset(tmp, "demo", seed, width=320, height=240, progress=False)
        ds = Dataset.open(tmp)
        picks = {}
        for scene in ds.by_kind("single_object"):
            cat = scene.meta.objects[0].category
            index, kps = _best_frame(scene)
            n = sum(v[3] for inst in kps.values() for v in inst.values())
            if cat not in picks or n > picks[cat][0]:
                picks[cat] = (n, scene, index, kps)
        best = (-1,)
        for clutter in ds.by_kind("multi_object"):  # the frame showing the most instances
            for frame in clutter.frames:
                n = len(np.unique(frame.instance_mask())) - 1
                if n > best[0]:
                    kps = read_yaml(layout.projected_keypoints_path(clutter.path))["frames"]
                    best = (n, clutter, frame.index, kps[frame.index])
        picks["clutter"] = best
        for cat, (_, scene, index, kps) in sorted(picks.items()):
            frame = scene.frame(index)
            images = {
                "rgb": frame.rgb(),
                "instances": colour_instances(frame.instance_mask()),
                "keypoints": keypoint_overlay(frame.rgb(), kps),
            }
            for kind, image in images.items():
                path = out_dir / f"sim_{cat}_{kind}.png"
                write_png(path, image)
                written.append(path)
    return written


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/images")
    for p in make_figures(target):
        print(p)
