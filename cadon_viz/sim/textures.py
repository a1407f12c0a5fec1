"""Procedural texture atlases (pure: numpy + OpenCV drawing, fully deterministic).

Each function draws an RGB ``uint8`` atlas laid out as the matching template
in :mod:`cadon_viz.sim.shapes` expects. Images are drawn in RGB order.
"""

from __future__ import annotations

import cv2
import numpy as np

from cadon_viz.sim import shapes

Colour = tuple[int, int, int]
_FONT = cv2.FONT_HERSHEY_DUPLEX


def _rect(img: np.ndarray, rect, colour: Colour) -> None:
    x0, y0, x1, y1 = (int(round(v)) for v in rect)
    img[y0:y1, x0:x1] = colour


def _text(img, text, centre, scale, colour, thickness=2, vertical=False) -> None:
    """Draws ``text`` centred at ``centre``; ``vertical`` rotates it to run top to bottom."""
    (w, h), base = cv2.getTextSize(text, _FONT, scale, thickness)
    canvas = np.zeros((h + base + 4, w + 4), np.uint8)
    cv2.putText(canvas, text, (2, h + 2), _FONT, scale, 255, thickness, cv2.LINE_AA)
    if vertical:
        canvas = cv2.rotate(canvas, cv2.ROTATE_90_CLOCKWISE)
    ch, cw = canvas.shape
    x0, y0 = int(centre[0] - cw / 2), int(centre[1] - ch / 2)
    x0c, y0c = max(x0, 0), max(y0, 0)
    x1c, y1c = min(x0 + cw, img.shape[1]), min(y0 + ch, img.shape[0])
    alpha = canvas[y0c - y0:y1c - y0, x0c - x0:x1c - x0, None].astype(np.float32) / 255.0
    region = img[y0c:y1c, x0c:x1c].astype(np.float32)
    img[y0c:y1c, x0c:x1c] = (region * (1 - alpha) + np.array(colour) * alpha).astype(np.uint8)


def _noise(img: np.ndarray, seed: int, amount: float = 6.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    grain = rng.normal(0.0, amount, size=img.shape[:2])[..., None]
    return np.clip(img.astype(np.float32) + grain, 0, 255).astype(np.uint8)


def _text_lines(img, x0, y0, x1, y1, colour, seed, line_h=10) -> None:
    """Rows of grey blocks standing in for small print."""
    rng = np.random.default_rng(seed)
    y = y0
    while y + line_h / 2 < y1:
        x = x0
        while x < x1:
            w = int(rng.integers(line_h, 5 * line_h))
            _rect(img, (x, y, min(x + w, x1), y + line_h // 2), colour)
            x += w + line_h // 2
        y += line_h


def _barcode(img, x0, y0, x1, y1, seed) -> None:
    _rect(img, (x0 - 4, y0 - 4, x1 + 4, y1 + 4), (250, 250, 250))
    rng = np.random.default_rng(seed)
    x = x0
    while x < x1:
        w = int(rng.integers(1, 5))
        if rng.random() < 0.55:
            _rect(img, (x, y0, min(x + w, x1), y1), (10, 10, 10))
        x += w


def _metal_cap(size: int, tab: bool, tint: Colour) -> np.ndarray:
    """Brushed-metal disc with concentric rings, and a pull tab on lids."""
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    r = np.hypot(xx - size / 2, yy - size / 2) / (size / 2)
    shade = 185 + 35 * np.cos(r * 40.0) * (r > 0.8) - 25 * r
    img = (shade[..., None] * np.array(tint, np.float32) / 255.0).clip(0, 255).astype(np.uint8)
    for ring in (0.93, 0.86, 0.5):
        cv2.circle(img, (size // 2, size // 2), int(ring * size / 2), (120, 120, 125), 2,
                   cv2.LINE_AA)
    if tab:
        c = size // 2
        cv2.ellipse(img, (c, int(c * 0.72)), (int(size * 0.1), int(size * 0.17)), 0, 0, 360,
                    (150, 150, 155), -1, cv2.LINE_AA)
        cv2.ellipse(img, (c, int(c * 0.72)), (int(size * 0.05), int(size * 0.09)), 0, 0, 360,
                    (90, 90, 95), -1, cv2.LINE_AA)
        cv2.circle(img, (c, int(c * 1.02)), int(size * 0.045), (110, 110, 115), -1, cv2.LINE_AA)
        cv2.ellipse(img, (c, int(c * 1.4)), (int(size * 0.16), int(size * 0.1)), 0, 0, 360,
                    (95, 95, 100), 3, cv2.LINE_AA)
    return img


def can_texture(brand: str, base: Colour, accent: Colour, ink: Colour, seed: int) -> np.ndarray:
    """Can atlas: wrap-around label (logo at the front, +x; barcode at the back) and caps."""
    width, height = shapes.CAN_ATLAS
    img = np.zeros((height, width, 3), np.uint8)
    label = np.full((512, 512, 3), base, np.uint8)
    _rect(label, (0, 0, 512, 60), accent)
    _rect(label, (0, 452, 512, 512), accent)
    _rect(label, (0, 60, 512, 70), ink)
    _rect(label, (0, 442, 512, 452), ink)
    cv2.ellipse(label, (256, 256), (120, 130), 0, 0, 360, accent, -1, cv2.LINE_AA)
    cv2.ellipse(label, (256, 256), (120, 130), 0, 0, 360, ink, 6, cv2.LINE_AA)
    _text(label, brand, (256, 230), 1.6, ink, 3)
    _text(label, "FINE QUALITY", (256, 300), 0.6, ink, 1)
    _text_lines(label, 370, 110, 500, 300, ink, seed)
    _text_lines(label, 12, 110, 142, 250, ink, seed + 1)
    _barcode(label, 30, 300, 110, 400, seed + 2)
    _text(label, brand[:3], (450, 380), 1.0, accent, 2)
    img[0:512] = label
    img[512:768, 0:256] = _metal_cap(256, True, (235, 235, 240))
    img[512:768, 256:512] = _metal_cap(256, False, (225, 225, 230))
    return _noise(img, seed)


def book_texture(
    title: str, author: str, cover: Colour, accent: Colour, ink: Colour, seed: int
) -> np.ndarray:
    """Book atlas: front cover, back cover, spine, and page edges."""
    width, height = shapes.BOOK_ATLAS
    img = np.zeros((height, width, 3), np.uint8)
    # front cover
    x0, y0, x1, y1 = shapes.BOOK_FRONT
    _rect(img, (x0, y0, x1, y1), cover)
    cv2.rectangle(img, (x0 + 14, y0 + 14), (x1 - 14, y1 - 14), accent, 4)
    _rect(img, (x0 + 30, y0 + 40, x1 - 30, y0 + 140), accent)
    for i, word in enumerate(title.split()[:2]):
        _text(img, word, ((x0 + x1) / 2, y0 + 70 + 45 * i), 1.1, ink, 2)
    rng = np.random.default_rng(seed)
    cx, cy = (x0 + x1) // 2, y0 + 260
    if rng.random() < 0.5:
        cv2.circle(img, (cx, cy), 60, accent, -1, cv2.LINE_AA)
        cv2.circle(img, (cx, cy), 32, cover, -1, cv2.LINE_AA)
    else:
        tri = np.array([[cx, cy - 70], [cx - 70, cy + 55], [cx + 70, cy + 55]], np.int32)
        cv2.fillPoly(img, [tri], accent, cv2.LINE_AA)
    _text(img, author, ((x0 + x1) / 2, y1 - 50), 0.8, accent, 2)
    # back cover: blurb and barcode
    x0, y0, x1, y1 = shapes.BOOK_BACK
    _rect(img, (x0, y0, x1, y1), cover)
    _rect(img, (x0 + 30, y0 + 40, x1 - 30, y0 + 260), accent)
    _text_lines(img, x0 + 45, y0 + 55, x1 - 45, y0 + 250, ink, seed + 1, 14)
    _barcode(img, x1 - 120, y1 - 90, x1 - 40, y1 - 40, seed + 2)
    # spine: bands, title running head to tail, publisher mark at the foot
    x0, y0, x1, y1 = shapes.BOOK_SPINE
    _rect(img, (x0, y0, x1, y1), cover)
    _rect(img, (x0, y0 + 20, x1, y0 + 32), accent)
    _rect(img, (x0, y1 - 32, x1, y1 - 20), accent)
    _text(img, title.upper(), ((x0 + x1) / 2, (y0 + y1) / 2 - 20), 0.75, accent, 2,
          vertical=True)
    cv2.circle(img, ((x0 + x1) // 2, y1 - 60), 12, accent, -1, cv2.LINE_AA)
    # page edges: cream paper with fine lines, thin cover boards at both faces
    paper = (236, 226, 200)
    for rect, along_x in ((shapes.BOOK_FORE, False), (shapes.BOOK_HEAD, True),
                          (shapes.BOOK_TAIL, True)):
        x0, y0, x1, y1 = rect
        _rect(img, rect, paper)
        lines = np.arange(x0 + 6, x1 - 6, 3) if not along_x else np.arange(y0 + 6, y1 - 6, 3)
        for i, p in enumerate(lines):
            c = (205 + 10 * (i % 2), 195 + 8 * (i % 3), 170)
            if along_x:
                _rect(img, (x0, p, x1, p + 1), c)
            else:
                _rect(img, (p, y0, p + 1, y1), c)
        if along_x:  # rows run back -> front cover
            _rect(img, (x0, y0, x1, y0 + 5), cover)
            _rect(img, (x0, y1 - 5, x1, y1), cover)
        else:  # fore-edge columns run front -> back cover
            _rect(img, (x0, y0, x0 + 5, y1), cover)
            _rect(img, (x1 - 5, y0, x1, y1), cover)
    return _noise(img, seed, 4.0)


def mug_texture(body: Colour, accent: Colour, inner: Colour, pattern: str, seed: int
                ) -> np.ndarray:
    """Mug atlas: outer wall with a pattern (``band``, ``dots``, ``stripes`` or ``dipped``),
    inside, rim, bottom and handle."""
    width, height = shapes.MUG_ATLAS
    img = np.zeros((height, width, 3), np.uint8)
    x0, y0, x1, y1 = shapes.MUG_OUTER
    _rect(img, shapes.MUG_OUTER, body)
    if pattern == "band":
        _rect(img, (x0, y0 + 60, x1, y0 + 120), accent)
        _rect(img, (x0, y0 + 130, x1, y0 + 140), accent)
    elif pattern == "dots":
        rng = np.random.default_rng(seed)
        for _ in range(70):
            cx, cy = int(rng.integers(x0, x1)), int(rng.integers(y0 + 12, y1 - 12))
            cv2.circle(img, (cx, cy), int(rng.integers(6, 14)), accent, -1, cv2.LINE_AA)
    elif pattern == "stripes":
        for x in range(x0, x1, 32):
            _rect(img, (x, y0, x + 12, y1), accent)
    elif pattern == "dipped":
        _rect(img, (x0, y0 + 150, x1, y1), accent)
    # a logo on the front (-y: a quarter turn before the +x middle of the rect)
    _text(img, "CAFE", (x0 + (x1 - x0) * 0.25, y0 + 95), 1.0, accent if pattern != "band"
          else body, 2)
    _rect(img, shapes.MUG_INNER, inner)
    _rect(img, shapes.MUG_INNER_BOTTOM, tuple(int(c * 0.85) for c in inner))
    _rect(img, shapes.MUG_BOTTOM, tuple(int(c * 0.8) for c in body))
    _rect(img, shapes.MUG_HANDLE, accent if pattern == "dipped" else body)
    _rect(img, shapes.MUG_RIM, inner)
    return _noise(img, seed, 3.0)
