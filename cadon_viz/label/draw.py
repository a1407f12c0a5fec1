"""The labelled image the panel shows: the frame enlarged, the chosen object outlined, every
label drawn as a marker with its name, skeleton edges between an object's labels.

Markers: a filled disc is visible, a ring occluded; a diamond marks a simulation
auto-label not yet reviewed (placing, moving or accepting it makes it a person's); the
selected keypoint has a yellow halo. Colours follow the keypoint's index in its category.
"""

from __future__ import annotations

import numpy as np

from cadon_viz.label.schema import Schema
from cadon_viz.label.simulation import SIMULATION
from cadon_viz.label.store import Label, LabelKey

MIN_DISPLAY_WIDTH = 640
OUTLINE = (255, 255, 255)
HALO = (255, 230, 0)
# tab10-like, bright enough on dark and light surfaces
PALETTE = ((31, 119, 255), (255, 127, 14), (44, 220, 44), (240, 40, 40), (180, 103, 255),
           (170, 100, 60), (255, 119, 214), (200, 200, 200), (220, 220, 30), (23, 230, 230))


def display_scale(width: int, min_width: int = MIN_DISPLAY_WIDTH) -> int:
    """Integer enlargement that makes an image at least ``min_width`` pixels wide."""
    return max(1, -(-min_width // max(1, width)))


def to_display(u: float, v: float, scale: int) -> tuple[int, int]:
    """Display pixel of image pixel ``(u, v)`` (pixel centres map to enlarged centres)."""
    return int(round((u + 0.5) * scale - 0.5)), int(round((v + 0.5) * scale - 0.5))


def colour_of(schema: Schema, category: str, name: str) -> tuple[int, int, int]:
    try:
        names = schema.category(category).keypoints
    except KeyError:
        return PALETTE[-1]
    return PALETTE[names.index(name) % len(PALETTE)] if name in names else PALETTE[-1]


def render(rgb: np.ndarray, labels: dict[LabelKey, Label], schema: Schema, *,
           instance_mask: np.ndarray | None = None, selected_object: int | None = None,
           selected: LabelKey | None = None, names: bool = True,
           scale: int | None = None) -> np.ndarray:
    """The enlarged ``uint8 (H*s, W*s, 3)`` picture of one frame and its labels.

    Args:
        rgb: The frame.
        labels: Labels of this frame.
        schema: Gives each keypoint its colour and each category its skeleton.
        instance_mask: Instance ids, to outline ``selected_object``.
        selected_object: Object instance being labelled.
        selected: The keypoint the next click places or moves.
        names: Write each label's name beside it.
        scale: Enlargement (default :func:`display_scale`).
    """
    import cv2

    h, w = rgb.shape[:2]
    s = scale or display_scale(w)
    out = cv2.resize(np.ascontiguousarray(rgb), (w * s, h * s), interpolation=cv2.INTER_NEAREST)
    if instance_mask is not None and selected_object:
        mask = (instance_mask == selected_object).astype(np.uint8)
        big = cv2.resize(mask, (w * s, h * s), interpolation=cv2.INTER_NEAREST)
        contours, _ = cv2.findContours(big, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(out, contours, -1, (0, 0, 0), 3)
        cv2.drawContours(out, contours, -1, OUTLINE, 1)
    radius = max(3, s + 1)
    _skeletons(out, labels, schema, s)
    for key in sorted(labels, key=lambda k: (k == selected, k)):
        label = labels[key]
        centre = to_display(label.u, label.v, s)
        colour = colour_of(schema, label.category, key.name)
        if key == selected:
            cv2.circle(out, centre, radius + 4, HALO, 2, cv2.LINE_AA)
        if label.annotator == SIMULATION:
            cv2.drawMarker(out, centre, (0, 0, 0), cv2.MARKER_DIAMOND, 2 * radius + 4, 3)
            cv2.drawMarker(out, centre, colour, cv2.MARKER_DIAMOND, 2 * radius + 2, 2)
        cv2.circle(out, centre, radius + 1, (0, 0, 0), 1, cv2.LINE_AA)
        if label.visibility >= 2:
            cv2.circle(out, centre, radius, colour, -1, cv2.LINE_AA)
        else:
            cv2.circle(out, centre, radius, colour, 2, cv2.LINE_AA)
        if names:
            _text(out, key.name, (centre[0] + radius + 3, centre[1] + 4), colour,
                  0.33 + 0.02 * (key == selected or key.object_id == selected_object))
    return out


def _skeletons(out: np.ndarray, labels: dict[LabelKey, Label], schema: Schema, s: int) -> None:
    import cv2

    by_object: dict[int, dict[str, Label]] = {}
    for key, label in labels.items():
        by_object.setdefault(key.object_id, {})[key.name] = label
    for placed in by_object.values():
        category = next(iter(placed.values())).category
        try:
            edges = schema.category(category).skeleton
        except KeyError:
            continue
        for a, b in edges:
            if a in placed and b in placed:
                pa = to_display(placed[a].u, placed[a].v, s)
                pb = to_display(placed[b].u, placed[b].v, s)
                cv2.line(out, pa, pb, (20, 20, 20), 3, cv2.LINE_AA)
                cv2.line(out, pa, pb, (235, 235, 235), 1, cv2.LINE_AA)


def _text(out: np.ndarray, text: str, origin: tuple[int, int], colour, size: float) -> None:
    import cv2

    font = cv2.FONT_HERSHEY_SIMPLEX
    cv2.putText(out, text, origin, font, size, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(out, text, origin, font, size, colour, 1, cv2.LINE_AA)
