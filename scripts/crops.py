"""Enlarged crops with a pixel grid, for looking at keypoints by eye.

Two uses (both write PNG contact sheets to look at, and a YAML list of what is on them):

``audit``: a random sample (fixed seed) of the visible simulation proposals of
review_bench.py's frames, each shown twice, centred on the proposal with a ring around it (the whole
object, and a close view with the grid), for a
verdict by eye (accept / move / delete) that review_bench.py then gives in the browser
(``--audit``). The sample is drawn before the review, from the same proposals the
browser imports.

``objects``: crops of whole objects (window from the object's instance mask), without any
keypoint drawn, and with the image coordinates written on the grid lines, for placing
keypoints from scratch (labelling/cb320_hand_clicks.yaml).

In both, image coordinate ``u`` is the centre of pixel column ``u`` (as in the tool); grid
lines run through pixel centres every 5 pixels, darker every 10.

    .venv/bin/python scripts/crops.py audit --dataset data/cb320 --n 100 --out /tmp/audit
    .venv/bin/python scripts/crops.py objects --dataset data/cb320 \\
        --images clutter_003:2 seq_005_can_03:7 --out /tmp/hand

``corners``: the same windows at the corners of an object's outline in the instance mask
(where to look for a book's corners; no keypoint is used).

``check``: a thin cross at each position of a clicks file, on 15x15-pixel windows at 12x,
to see whether it sits on the vertex it names (and move it by eye where not).

``zoom``: 25x25-pixel windows at 12x around rough positions read off those crops, with
every 5th coordinate written, to read a position to a fraction of a pixel:

    .venv/bin/python scripts/crops.py zoom --dataset data/cb320 --out /tmp/z.png \\
        --at test_001_book_05:0:178:57
"""

from __future__ import annotations

import argparse
import random
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, ImageDraw

# review_bench.py lies beside this script: Python puts a script's folder on sys.path
from review_bench import chosen_frames

from cadon_viz.data import Dataset
from cadon_viz.label.frame import labelable_objects
from cadon_viz.label.schema import load_schema
from cadon_viz.label.simulation import sim_labels

ROOT = Path(__file__).resolve().parents[1]

SCHEMA = ROOT / "labelling" / "schemas" / "shipped.yaml"


def crop(rgb: np.ndarray, x0: int, y0: int, w: int, h: int, scale: int,
         ring: tuple[float, float] | None = None, numbers: bool = False) -> Image.Image:
    """``rgb[y0:y0+h, x0:x0+w]`` enlarged ``scale`` times with the grid (outside the image:
    grey); ``ring`` draws a ring of radius 2.5 px around that image position."""
    H, W = rgb.shape[:2]
    tile = np.full((h, w, 3), 128, np.uint8)
    ya, yb, xa, xb = max(y0, 0), min(y0 + h, H), max(x0, 0), min(x0 + w, W)
    if ya < yb and xa < xb:
        tile[ya - y0:yb - y0, xa - x0:xb - x0] = rgb[ya:yb, xa:xb, :3]
    img = Image.fromarray(tile).resize((w * scale, h * scale), Image.NEAREST)
    draw = ImageDraw.Draw(img, "RGBA")

    def X(u: float) -> float:  # image coordinate -> crop pixel (pixel centres at +0.5)
        return (u - x0 + 0.5) * scale

    def Y(v: float) -> float:
        return (v - y0 + 0.5) * scale

    for u in range(x0, x0 + w):
        if u % 5 == 0:
            draw.line([(X(u), 0), (X(u), h * scale)],
                      fill=(0, 255, 255, 150 if u % 10 == 0 else 70), width=1)
            if numbers and u % (5 if w <= 25 else 10) == 0:
                draw.text((X(u) + 2, 1), str(u), fill=(255, 255, 0, 255))
    for v in range(y0, y0 + h):
        if v % 5 == 0:
            draw.line([(0, Y(v)), (w * scale, Y(v))],
                      fill=(0, 255, 255, 150 if v % 10 == 0 else 70), width=1)
            if numbers and v % (5 if h <= 25 else 10) == 0:
                draw.text((1, Y(v) + 1), str(v), fill=(255, 255, 0, 255))
    if ring is not None:
        cx, cy, r = X(ring[0]), Y(ring[1]), 2.5 * scale
        draw.ellipse([cx - r, cy - r, cx + r, cy + r], outline=(255, 0, 255, 255), width=2)
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            draw.line([(cx + dx * r, cy + dy * r), (cx + dx * 2 * r, cy + dy * 2 * r)],
                      fill=(255, 0, 255, 255), width=2)
    return img


def sheet(tiles: list[tuple[str, Image.Image]], cols: int) -> Image.Image:
    """Tiles in a grid, each with its title above it."""
    tw = max(t.width for _, t in tiles)
    th = max(t.height for _, t in tiles) + 14
    rows = (len(tiles) + cols - 1) // cols
    out = Image.new("RGB", (cols * (tw + 6), rows * (th + 6)), (255, 255, 255))
    draw = ImageDraw.Draw(out)
    for i, (title, t) in enumerate(tiles):
        x, y = (i % cols) * (tw + 6), (i // cols) * (th + 6)
        draw.text((x + 2, y + 1), title, fill=(0, 0, 0))
        out.paste(t, (x, y + 14))
    return out


def audit(args) -> None:
    ds, schema = Dataset.open(args.dataset), load_schema(SCHEMA)
    multi = {s.name for s in ds.evaluation_clutter()}
    pool = []
    for scene_name, frame in chosen_frames(ds, args.multi, args.test, args.train):
        scene = ds.scene(scene_name)
        names = {o.instance_id: o.object for o in scene.meta.objects}
        for key, label in sorted(sim_labels(scene, frame, schema).items()):
            if label.visibility == 2:
                kind = "multi" if scene_name in multi else "single"
                pool.append((kind, key, label, names.get(key.object_id)))
    rng = random.Random(args.seed)
    sample = []
    for kind in ("multi", "single"):
        mine = [p for p in pool if p[0] == kind]
        sample += rng.sample(mine, args.n // 2)
    args.out.mkdir(parents=True, exist_ok=True)
    listing, tiles = [], []
    for i, (kind, key, label, obj) in enumerate(sample):
        fr = ds.scene(key.scene).frame(key.frame)
        rgb, mask = fr.rgb(), fr.instance_mask()
        near = crop(rgb, int(round(label.u)) - args.window // 2,
                    int(round(label.v)) - args.window // 2, args.window, args.window,
                    args.scale, ring=(label.u, label.v))
        rows, cols = np.nonzero(mask == key.object_id)  # context: the whole object
        side = max(int(cols.max() - cols.min()), int(rows.max() - rows.min())) + 8
        cu, cv = (int(cols.max()) + int(cols.min())) // 2, (int(rows.max()) + int(rows.min())) // 2
        far = crop(rgb, cu - side // 2, cv - side // 2, side, side,
                   max(1, near.width // side), ring=(label.u, label.v))
        both = Image.new("RGB", (far.width + near.width + 4, near.height), (255, 255, 255))
        both.paste(far, (0, 0))
        both.paste(near, (far.width + 4, 0))
        tiles.append((f"{i} {obj} {key.name}", both))
        listing.append({"i": i, "kind": kind, "scene": key.scene, "frame": key.frame,
                        "object_id": key.object_id, "object": obj, "name": key.name})
    per = args.per_sheet
    for s in range(0, len(tiles), per):
        sheet(tiles[s:s + per], args.cols).save(args.out / f"audit_{s // per:02d}.png")
    (args.out / "sample.yaml").write_text(yaml.safe_dump(listing, sort_keys=False))
    print(f"{len(sample)} proposals of {len(pool)} visible; sheets in {args.out}")


def objects(args) -> None:
    ds, schema = Dataset.open(args.dataset), load_schema(SCHEMA)
    args.out.mkdir(parents=True, exist_ok=True)
    for spec in args.images:
        scene_name, frame = spec.split(":")
        scene = ds.scene(scene_name)
        fr = scene.frame(int(frame))
        rgb, mask = fr.rgb(), fr.instance_mask()
        tiles = []
        for obj in labelable_objects(scene, schema, mask):
            rows, cols = np.nonzero(mask == obj.instance_id)
            if len(rows) < args.min_pixels:
                continue
            pad = 4
            x0, y0 = int(cols.min()) - pad, int(rows.min()) - pad
            w, h = int(cols.max()) - x0 + 1 + pad, int(rows.max()) - y0 + 1 + pad
            scale = max(2, min(args.scale, args.max_side // max(w, h)))
            tiles.append((f"{scene_name}:{frame} #{obj.instance_id} {obj.object}",
                          crop(rgb, x0, y0, w, h, scale, numbers=True)))
        for title, t in tiles:
            name = title.split()[1].lstrip("#")
            t.save(args.out / f"{scene_name}_{int(frame)}_{name}.png")
        if tiles:
            full = Image.fromarray(rgb[..., :3]).resize((rgb.shape[1] * 2, rgb.shape[0] * 2),
                                                       Image.NEAREST)
            full.save(args.out / f"{scene_name}_{int(frame)}_full.png")
        print(spec, [t for t, _ in tiles])


def outline_corners(mask: np.ndarray, object_id: int, n: int = 4) -> list[tuple[int, int]]:
    """Corners of the object's outline in the instance mask (the largest contour,
    simplified to about ``n`` vertices): where to put zoom windows for a book's corners.
    Only the outline is used, never a keypoint."""
    import cv2

    m = (mask == object_id).astype(np.uint8)
    contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    c = max(contours, key=cv2.contourArea)
    eps = 0.01 * cv2.arcLength(c, True)
    poly = cv2.approxPolyDP(c, eps, True)
    while len(poly) > n and eps < 1e4:
        eps *= 1.3
        poly = cv2.approxPolyDP(c, eps, True)
    return [(int(x), int(y)) for x, y in poly[:, 0]]


def corners(args) -> None:
    """Zoom windows at the outline corners of objects (``SCENE:FRAME:ID``)."""
    ds = Dataset.open(args.dataset)
    tiles = []
    for spec in args.objects:
        scene_name, frame, object_id = spec.split(":")
        fr = ds.scene(scene_name).frame(int(frame))
        rgb, mask = fr.rgb(), fr.instance_mask()
        for u, v in outline_corners(mask, int(object_id), args.n):
            tiles.append((f"{spec} @{u},{v}", crop(rgb, u - 12, v - 12, 25, 25, 12,
                                                  numbers=True)))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    for s in range(0, len(tiles), 6):
        sheet(tiles[s:s + 6], 3).save(args.out.with_name(f"{args.out.stem}_{s // 6}.png"))


def check(args) -> None:
    """15x15-pixel windows at 12x with a thin cross (open at the centre) at each position
    of a clicks file (scene -> frame -> object id -> keypoint -> [u, v]), to see by eye
    whether it sits on the vertex it names."""
    clicks = yaml.safe_load(args.clicks.read_text())
    ds = Dataset.open(args.dataset)
    tiles = []
    for scene_name, frames in clicks.items():
        for frame, objects in frames.items():
            rgb = ds.scene(scene_name).frame(int(frame)).rgb()
            for _object_id, keypoints in objects.items():
                for name, (u, v) in keypoints.items():
                    x0, y0, s = round(u) - 7, round(v) - 7, 12
                    img = crop(rgb, x0, y0, 15, 15, s, numbers=True)
                    draw = ImageDraw.Draw(img)
                    X, Y = (u - x0 + 0.5) * s, (v - y0 + 0.5) * s
                    for a, b in ((-30, -6), (6, 30)):
                        draw.line([(X + a, Y), (X + b, Y)], fill=(255, 0, 255), width=1)
                        draw.line([(X, Y + a), (X, Y + b)], fill=(255, 0, 255), width=1)
                    tiles.append((f"{scene_name[:12]}:{frame} {name.replace('_corner', '')}",
                                  img))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    for k in range(0, len(tiles), 15):
        sheet(tiles[k:k + 15], 5).save(args.out.with_name(f"{args.out.stem}_{k // 15}.png"))


def zoom(args) -> None:
    """25x25-pixel windows at 12x around rough positions read off an ``objects`` crop,
    numbered every 5 pixels, nothing drawn on them."""
    ds = Dataset.open(args.dataset)
    tiles = []
    for spec in args.at:
        scene_name, frame, u, v = spec.split(":")[:4]
        rgb = ds.scene(scene_name).frame(int(frame)).rgb()
        tiles.append((spec, crop(rgb, round(float(u)) - 12, round(float(v)) - 12, 25, 25, 12,
                                 numbers=True)))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    sheet(tiles, args.cols).save(args.out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    a = sub.add_parser("audit")
    a.add_argument("--dataset", type=Path, required=True)
    a.add_argument("--out", type=Path, required=True)
    a.add_argument("--n", type=int, default=100, help="half multi-object, half single")
    a.add_argument("--seed", type=int, default=16)
    a.add_argument("--multi", type=int, default=4)
    a.add_argument("--test", type=int, default=12)
    a.add_argument("--train", type=int, default=9)
    a.add_argument("--window", type=int, default=24, help="close view, image pixels")
    a.add_argument("--scale", type=int, default=9, help="close view enlargement")
    a.add_argument("--per-sheet", type=int, default=8)
    a.add_argument("--cols", type=int, default=2)
    o = sub.add_parser("objects")
    o.add_argument("--dataset", type=Path, required=True)
    o.add_argument("--out", type=Path, required=True)
    o.add_argument("--images", nargs="+", required=True, help="SCENE:FRAME ...")
    o.add_argument("--scale", type=int, default=8)
    o.add_argument("--max-side", type=int, default=900)
    o.add_argument("--min-pixels", type=int, default=150)
    z = sub.add_parser("zoom")
    z.add_argument("--dataset", type=Path, required=True)
    z.add_argument("--out", type=Path, required=True, help="PNG file")
    z.add_argument("--at", nargs="+", required=True, help="SCENE:FRAME:U:V[:NOTE] ...")
    z.add_argument("--cols", type=int, default=3)
    k = sub.add_parser("corners")
    k.add_argument("--dataset", type=Path, required=True)
    k.add_argument("--out", type=Path, required=True, help="PNG file stem")
    k.add_argument("--objects", nargs="+", required=True, help="SCENE:FRAME:ID ...")
    k.add_argument("--n", type=int, default=4)
    c = sub.add_parser("check")
    c.add_argument("--dataset", type=Path, required=True)
    c.add_argument("--out", type=Path, required=True, help="PNG file stem")
    c.add_argument("--clicks", type=Path, required=True, help="clicks YAML")
    args = ap.parse_args()
    {"audit": audit, "objects": objects, "zoom": zoom, "corners": corners,
     "check": check}[args.what](args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
