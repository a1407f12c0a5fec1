"""Seconds of ``import-bop`` on N frames against only decoding the same PNGs, in one run.

Usage: ``python bench/import_bop.py [--frames 1000 --width 640 --height 480 --objects 3]``.

A synthetic BOP root is written first (one static scene, box models, camera poses
given, depth_scale 0.1 so depth is rescaled; every image a distinct noisy PNG so the
file cache holds real data). *read* decodes each frame's rgb, depth and mask_visib
PNGs with OpenCV; *import* is :func:`cadon_viz.bop.importer.import_bop` end to end
(validation, conversion, keypoint projection, every file written, the scene renamed
into place). Target: 1,000 frames of 640x480 in at most 60 s on 2 cores. The last line
of stdout is one JSON object.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import tyro


@dataclass(frozen=True)
class ImportBopBenchConfig:
    """Options of the import-bop benchmark."""

    frames: int = 1000
    """Frames of the BOP scene."""
    width: int = 640
    """Image width (pixels)."""
    height: int = 480
    """Image height (pixels)."""
    objects: int = 3
    """Box models in the scene."""
    workers: int = 2
    """import-bop --workers."""
    work_dir: str | None = None
    """Where the root and the import are written (default: a temporary folder)."""


def write_root(root: Path, frames: int, width: int, height: int, objects: int) -> None:
    """A one-scene BOP root: ``frames`` images of ``objects`` boxes seen from a static camera
    path (the poses need not match the pixels for a timing)."""
    from cadon_viz.bop import ply
    from cadon_viz.geometry import invert_transform, look_at

    rng = np.random.default_rng(0)
    models = root / "models"
    models.mkdir(parents=True)
    info = {}
    for obj_id in range(1, objects + 1):
        (models / f"obj_{obj_id:06d}.ply").write_text(ply.ply_text(*ply.box_mesh([40.0] * 3)))
        info[str(obj_id)] = {"diameter": 138.6}
    (models / "models_info.json").write_text(json.dumps(info))
    scene = root / "test" / "000001"
    for sub in ("rgb", "depth", "mask_visib"):
        (scene / sub).mkdir(parents=True)
    K = [600.0, 0, width / 2 - 0.5, 0, 600.0, height / 2 - 0.5, 0, 0, 1]
    yy, xx = np.mgrid[0:height, 0:width]
    base = np.stack([xx * 255 // width, yy * 255 // height, (xx + yy) % 256], -1)
    cameras, gts = {}, {}
    for im in range(frames):
        noise = rng.integers(0, 24, (height, width, 3))
        cv2.imwrite(str(scene / "rgb" / f"{im:06d}.png"), (base + noise).astype(np.uint8))
        depth = 6000 + 40 * (xx % 50) + rng.integers(0, 30, (height, width))
        cv2.imwrite(str(scene / "depth" / f"{im:06d}.png"), depth.astype(np.uint16))
        T_wc = look_at(np.array([0.6 * np.cos(im / 50), 0.6 * np.sin(im / 50), 0.5]),
                       np.zeros(3))
        T_cw = invert_transform(T_wc)
        cameras[str(im)] = {"cam_K": K, "depth_scale": 0.1,
                            "cam_R_w2c": T_cw[:3, :3].ravel().tolist(),
                            "cam_t_w2c": (T_cw[:3, 3] * 1000).tolist()}
        gts[str(im)] = []
        for g in range(objects):
            T_wo = np.eye(4)
            T_wo[:3, 3] = [0.1 * g - 0.1, 0.0, 0.04]
            T_co = T_cw @ T_wo
            gts[str(im)].append({"obj_id": g + 1, "cam_R_m2c": T_co[:3, :3].ravel().tolist(),
                                 "cam_t_m2c": (T_co[:3, 3] * 1000).tolist()})
            mask = np.zeros((height, width), np.uint8)
            cv2.circle(mask, (width * (g + 1) // (objects + 1), height // 2), height // 6, 255, -1)
            cv2.imwrite(str(scene / "mask_visib" / f"{im:06d}_{g:06d}.png"), mask)
    (scene / "scene_camera.json").write_text(json.dumps(cameras))
    (scene / "scene_gt.json").write_text(json.dumps(gts))


def read_all(root: Path) -> int:
    """Decodes every PNG the import reads; returns the number of files."""
    scene = root / "test" / "000001"
    n = 0
    for sub in ("rgb", "depth", "mask_visib"):
        for path in sorted((scene / sub).iterdir()):
            image = cv2.imdecode(np.fromfile(path, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
            assert image is not None
            n += 1
    return n


def main() -> None:
    args = tyro.cli(ImportBopBenchConfig, description=__doc__.splitlines()[0])

    from cadon_viz.bop.importer import ImportOptions, import_bop

    work = Path(tempfile.mkdtemp(prefix="bench-import-bop-", dir=args.work_dir))
    try:
        t0 = time.perf_counter()
        write_root(work / "bop", args.frames, args.width, args.height, args.objects)
        print(f"wrote the BOP root in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
        t0 = time.perf_counter()
        files = read_all(work / "bop")
        t_read = time.perf_counter() - t0
        t0 = time.perf_counter()
        import_bop(work / "bop", work / "out", ImportOptions(workers=args.workers,
                                                             progress=False))
        t_import = time.perf_counter() - t0
    finally:
        shutil.rmtree(work, ignore_errors=True)
    n = args.frames
    print(f"read:   {t_read:7.2f} s ({files} PNGs, {1000 * t_read / n:.1f} ms/frame)")
    print(f"import: {t_import:7.2f} s ({1000 * t_import / n:.1f} ms/frame, "
          f"{args.workers} worker(s))")
    print(json.dumps({
        "import_over_read": round(t_import / t_read, 3),
        "import_s": round(t_import, 2), "read_s": round(t_read, 2),
        "frames": n, "width": args.width, "height": args.height, "objects": args.objects,
        "workers": args.workers,
        "import_s_per_1000_frames": round(1000 * t_import / n, 1),
    }))


if __name__ == "__main__":
    main()
