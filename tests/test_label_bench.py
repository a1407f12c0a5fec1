"""The decision rules and the audit file of scripts/review_bench.py, and the outline
corners of scripts/crops.py (no browser, no dataset)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))

from crops import crop, outline_corners  # noqa: E402
from review_bench import decide, load_audit  # noqa: E402


def _scene():
    mask = np.zeros((20, 30), np.int32)
    mask[5:15, 5:20] = 2  # object 2
    mask[5:15, 20:25] = 3  # object 3 beside it
    depth = np.full((20, 30), 1.0, np.float32)
    depth[5:15, 5:20] = 0.5
    return mask, depth


def test_occluded_proposals_and_proposals_on_their_object_are_accepted():
    mask, depth = _scene()
    assert decide(mask, 2, 10.2, 9.8, 1, 2.0) == ("accept", None, "rule")
    assert decide(mask, 2, 10.2, 9.8, 2, 2.0, depth, 0.503, 0.008) == ("accept", None, "rule")
    assert decide(mask, 2, 3.0, 3.0, 1, 2.0, depth, 0.9, 0.008) == ("accept", None, "rule")


def test_mask_rule_moves_a_near_miss_and_deletes_a_far_one():
    mask, _ = _scene()
    assert decide(mask, 2, 20.4, 9.0, 2, 2.0) == ("move", (19.0, 9.0), "mask")
    assert decide(mask, 2, 24.0, 9.0, 2, 2.0) == ("delete", None, "mask")
    assert decide(mask, 7, 10.0, 9.0, 2, 2.0) == ("delete", None, "mask")  # not in frame


def test_surface_rule_deletes_a_point_off_the_surface_its_pixel_shows():
    mask, depth = _scene()
    assert decide(mask, 2, 10.0, 9.0, 2, 2.0, depth, 0.509, 0.008) == \
        ("delete", None, "surface")
    assert decide(mask, 2, 10.0, 9.0, 2, 2.0, depth, 0.491, 0.008) == \
        ("delete", None, "surface")
    # without the keypoint's depth, or with no limit, the rule does not apply
    assert decide(mask, 2, 10.0, 9.0, 2, 2.0, depth, None, 0.008)[0] == "accept"
    assert decide(mask, 2, 10.0, 9.0, 2, 2.0, depth, 0.6)[0] == "accept"


def test_audit_verdicts_are_read_and_bad_ones_refused(tmp_path):
    good = tmp_path / "audit.yaml"
    good.write_text("verdicts:\n"
                    "- {scene: a, frame: 1, object_id: 2, name: lid_center, verdict: accept}\n"
                    "- {scene: a, frame: 1, object_id: 2, name: bottom_center, verdict: delete}\n"
                    "- {scene: b, frame: 0, object_id: 1, name: cover_center, "
                    "verdict: [10.5, 20.0]}\n")
    assert load_audit(good) == {("a", 1, 2, "lid_center"): "accept",
                                ("a", 1, 2, "bottom_center"): "delete",
                                ("b", 0, 1, "cover_center"): [10.5, 20.0]}
    assert load_audit(None) == {}
    bad = tmp_path / "bad.yaml"
    bad.write_text("verdicts:\n- {scene: a, frame: 1, object_id: 2, name: x, verdict: maybe}\n")
    with pytest.raises(ValueError, match="bad verdict 'maybe'"):
        load_audit(bad)


def test_outline_corners_of_a_tilted_square_and_the_crop_grid():
    import cv2

    mask = np.zeros((60, 60), np.int32)
    square = np.array([[30, 8], [52, 30], [30, 52], [8, 30]], np.int32)
    cv2.fillPoly(mask, [square], 5)
    found = sorted(outline_corners(mask, 5))
    assert len(found) == 4
    for (u, v), (x, y) in zip(found, sorted(map(tuple, square)), strict=True):
        assert abs(u - x) <= 1 and abs(v - y) <= 1
    rgb = np.zeros((60, 60, 3), np.uint8)
    tile = crop(rgb, -5, -5, 20, 10, 4, ring=(0.0, 0.0), numbers=True)
    assert tile.size == (80, 40)
    assert tile.getpixel((0, 10))[:3] == (128, 128, 128)  # outside the image: grey
