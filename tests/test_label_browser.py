"""The labelling tool in a real headless chromium, against `cadon-label serve` subprocesses.

Every action is a real mouse click on the page: canvas clicks aimed at image pixels (see
cadon_viz.testing.label_driver.LabelDriver.calibrate), buttons and dropdowns of the control
panel. What is checked is what the page shows and what the journal on disk holds.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cadon_viz.cli import label_main
from cadon_viz.data import Dataset
from cadon_viz.data.keypoints import load_keypoints
from cadon_viz.label.schema import load_schema
from cadon_viz.label.simulation import sim_labels
from cadon_viz.label.store import LabelKey, LabelStore
from cadon_viz.testing import CHROMIUM, LabelDriver, Server

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian chromium at /usr/bin/chromium"),
]
SCHEMA = Path(__file__).resolve().parents[1] / "labelling" / "schemas" / "shipped.yaml"
IMAGE = "clutter_000 / 000000"
MUG, CAN = "#1 mug (mug_02)", "#2 can (can_02)"  # the tiny preset's clutter_000



@pytest.fixture(scope="module")
def server(tiny_sim, tmp_path_factory):
    out = tmp_path_factory.mktemp("labels") / "tiny"
    s = Server(tiny_sim, SCHEMA, out)
    s.out = out
    yield s
    s.stop()


def _near(label, u, v, tol=0.35):
    return label is not None and abs(label.u - u) <= tol and abs(label.v - v) <= tol


def _cli(*args) -> int:
    with pytest.raises(SystemExit) as e:
        label_main(list(args))
    return e.value.code


def test_place_move_occlude_delete_undo_redo_by_clicking(server, browser):
    d = LabelDriver(browser, server.url)
    store = LabelStore(server.out)
    try:
        d.calibrate()
        d.choose("Image", IMAGE)
        d.choose("Object", CAN)
        d.choose("Keypoint", "lid_center")
        d.place(44.0, 19.0)
        key = LabelKey("clutter_000", 0, 2, "lid_center")
        assert _near(store.get(key), 44.0, 19.0)
        d.wait_text("lid_center: (44.0, 19.0) visible, tester")
        # the next keypoint to do was chosen for us
        assert d.page.get_by_label("Keypoint", exact=True).input_value() == "bottom_rim_front"
        d.choose("Keypoint", "label_front")
        d.place(42.7, 23.8)
        assert _near(store.get(LabelKey("clutter_000", 0, 2, "label_front")), 42.7, 23.8)
        # move: Select clicks the marker, the next click moves it
        d.button("Select")
        d.click_pixel(44.3, 19.2)
        d.wait_text("Selected lid_center")
        d.place(45.0, 18.0)
        assert _near(store.get(key), 45.0, 18.0)
        d.edit("Toggle occluded")
        assert store.get(key).visibility == 1
        d.wait_text("lid_center: (45.0, 18.0) occluded")
        d.edit("Delete")
        assert store.get(key) is None
        d.wait_text("lid_center: to do")
        d.edit("Undo")
        assert _near(store.get(key), 45.0, 18.0) and store.get(key).visibility == 1
        d.edit("Redo")
        assert store.get(key) is None
        d.edit("Undo")
        d.wait_text("lid_center: (45.0, 18.0) occluded")
        # Pick object: a click on the mug selects it
        d.button("Pick object")
        d.click_pixel(33.8, 25.8)
        d.wait_text("Click mode Place: a click places / moves handle_top of #1")
    finally:
        d.close()


def test_two_clients_at_once(server, browser):
    a, b = LabelDriver(browser, server.url), LabelDriver(browser, server.url)
    store = LabelStore(server.out)
    try:
        for d, obj, name in ((a, MUG, "rim_front"), (b, CAN, "bottom_center")):
            d.calibrate()
            d.choose("Image", "clutter_000 / 000001")
            d.choose("Object", obj)
            d.choose("Keypoint", name)
        sa, sb = a.saved_serial(), b.saved_serial()
        a.click_pixel(30.0, 27.0)  # both click before either waits
        b.click_pixel(40.0, 24.0)
        a.wait_saved(sa)
        b.wait_saved(sb)
        labels = store.labels()
        assert _near(labels.get(LabelKey("clutter_000", 1, 1, "rim_front")), 30.0, 27.0)
        assert _near(labels.get(LabelKey("clutter_000", 1, 2, "bottom_center")), 40.0, 24.0)
        # each tab shows the other's label without reloading
        a.choose("Object", CAN)
        a.wait_text("bottom_center: (40.0, 24.0) visible")
        b.choose("Object", MUG)
        b.wait_text("rim_front: (30.0, 27.0) visible")
        b.choose("Keypoint", "rim_front")
        b.place(31.0, 28.0)  # b moves a's label; a sees the move
        a.choose("Object", MUG)
        a.wait_text("rim_front: (31.0, 28.0) visible")
    finally:
        a.close()
        b.close()


def test_sigkill_loses_nothing_shown_as_saved(tiny_sim, browser, tmp_path):
    out = tmp_path / "killed"
    server = Server(tiny_sim, SCHEMA, out)
    placed = {}
    try:
        d = LabelDriver(browser, server.url)
        d.calibrate()
        d.choose("Image", IMAGE)
        d.choose("Object", MUG)
        for name, (u, v) in (("handle_top", (36.6, 25.5)), ("rim_front", (31.4, 26.0)),
                             ("rim_back", (35.9, 30.9))):
            d.choose("Keypoint", name)
            d.place(u, v)
            placed[name] = (u, v)
        d.choose("Keypoint", "bottom_center")
        d.click_pixel(33.8, 25.5)  # not waited for: may or may not be saved
        server.kill()
        d.close()
    finally:
        server.stop()
    again = Server(tiny_sim, SCHEMA, out)
    try:
        labels = LabelStore(out).labels()
        for name, (u, v) in placed.items():
            assert _near(labels.get(LabelKey("clutter_000", 0, 1, name)), u, v), name
        d = LabelDriver(browser, again.url)
        d.choose("Image", IMAGE)
        d.choose("Object", MUG)
        for name, (u, v) in placed.items():
            d.wait_text(f"{name}: ({u:.1f}, {v:.1f}) visible")
        # review the simulation labels of the other object, accept them, export, import
        d.choose("Object", CAN)
        before = d.saved_serial()
        d.button("Import simulation labels")
        d.wait_saved(before)
        d.wait_text("simulation")
        before = d.saved_serial()
        d.edit("Accept object")
        d.wait_saved(before)  # shown as saved before the page closes
        d.close()
    finally:
        again.stop()
    labels = LabelStore(out).labels()
    ds, schema = Dataset.open(tiny_sim), load_schema(SCHEMA)
    sims = sim_labels(ds.scene("clutter_000"), 0, schema)
    for key, label in sims.items():
        if key.object_id == 2:
            assert _near(labels[key], label.u, label.v, 1e-6) and labels[key].annotator == "tester"
    kp = out / "keypoints.json"
    assert _cli("export", str(kp)) == 0
    content = load_keypoints(kp)
    assert len(content.keypoints) == len(labels)
    assert _cli("export", str(out / "coco.json"), "--format", "coco") == 0
    assert _cli("import", str(kp), "--labels", str(tmp_path / "again")) == 0
    back = LabelStore(tmp_path / "again").labels()
    assert set(back) == set(labels)
    assert all(_near(back[k], labels[k].u, labels[k].v, 1e-6) for k in labels)
    assert _cli("stats", str(out)) == 0
