"""The labelling page on a full disk, in a real headless chromium against a `cadon-label
serve` subprocess whose labelling folder is a 64 KiB tmpfs (issue [robust], item 1).

Labels are placed by clicking until the disk fills: the page must then say the save
failed ("NOT saved", naming the journal), never "Saved"; after the disk is freed the page
saves again, and `cadon-label export` holds every label the page acknowledged.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest
from test_label_durability_support import fill, pad, small_disk

from cadon_viz.cli import label_main
from cadon_viz.data.keypoints import load_keypoints
from cadon_viz.label.store import JOURNAL, Edit, Label, LabelKey, LabelStore
from cadon_viz.testing import CHROMIUM, LabelDriver, Server

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian chromium at /usr/bin/chromium"),
]
SCHEMA = Path(__file__).resolve().parents[1] / "labelling" / "schemas" / "shipped.yaml"
IMAGE, CAN = "clutter_000 / 000000", "#2 can (can_02)"  # the tiny preset's clutter_000
NAMES = ("top_rim_front", "top_rim_back", "lid_center", "bottom_rim_front", "bottom_center",
         "label_front", "label_back", "label_left")
NOT_SAVED = re.compile(r"NOT saved \(click \d+\)")  # the page's refusal, naming its click


def _refusal(text: str) -> str | None:
    """The last "NOT saved (click N)" of the page's text, or None."""
    found = NOT_SAVED.findall(text)
    return found[-1] if found else None


def _attempt(d: LabelDriver, u: float, v: float, timeout: float = 60.0) -> int | None:
    """Clicks pixel ``(u, v)``; returns the serial of the "Saved" that follows, or None when
    the page refuses this click (a refusal names its click, so an earlier one still on the
    page is not taken for this click's answer)."""
    before, refused_before = d.saved_serial(), _refusal(d.text())
    d.click_pixel(u, v)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if d.saved_serial() > before:
            return d.saved_serial()
        refused = _refusal(d.text())
        if refused is not None and refused != refused_before:
            return None
        time.sleep(0.05)
    raise TimeoutError(f"neither saved nor refused: {d.text()[-400:]}")


def test_a_full_disk_shows_not_saved_and_export_keeps_every_acknowledged_label(
        tiny_sim, browser, tmp_path):
    with small_disk(tmp_path / "disk") as disk:
        out = disk / "labels"
        server = Server(tiny_sim, SCHEMA, out)
        acknowledged: dict[LabelKey, tuple[float, float]] = {}
        try:
            d = LabelDriver(browser, server.url)
            d.calibrate()
            d.choose("Image", IMAGE)
            d.choose("Object", CAN)
            d.choose("Keypoint", NAMES[0])
            d.place(40.0, 20.0)
            acknowledged[LabelKey("clutter_000", 0, 2, NAMES[0])] = (40.0, 20.0)
            other = LabelStore(out)  # another writer leaves the journal's last page nearly full
            pad(other.path, lambda i: other.apply_many([Edit(
                LabelKey("clutter_000", 1, 2, "lid_center"), Label("can", 10.0 + i, 9.0),
                "pad")]), most=300)
            filler = fill(disk)
            refused = None
            for i, name in enumerate(NAMES[1:], start=1):
                d.choose("Keypoint", name)
                u, v = 38.0 + i, 22.0
                serial = _attempt(d, u, v)
                if serial is None:
                    refused = LabelKey("clutter_000", 0, 2, name)
                    break
                acknowledged[LabelKey("clutter_000", 0, 2, name)] = (u, v)
            assert refused is not None, "the page never said the save failed"
            status = d.text()
            assert LabelStore(out).get(refused) is None
            filler.unlink()  # space again: the same click now saves
            d.choose("Keypoint", refused.name)
            assert _attempt(d, 45.0, 25.0) is not None
            acknowledged[refused] = (45.0, 25.0)
            d.close()
        finally:
            server.stop()
        with pytest.raises(SystemExit) as done:
            label_main(["export", str(out / "keypoints.json")])
        assert done.value.code == 0
        content = load_keypoints(out / "keypoints.json")
        got = {}
        for k in content.keypoints:
            inst = content.instance(k.instance)
            image = content.image(inst.image)
            got[LabelKey(image.scene, image.frame, inst.object_id, k.name)] = (k.u, k.v)
        for key, (u, v) in acknowledged.items():
            assert key in got, f"{key} was shown as saved but is not in the export"
            assert abs(got[key][0] - u) <= 0.35 and abs(got[key][1] - v) <= 0.35, key
        assert "No space left on device" in status and JOURNAL in status  # names the file
