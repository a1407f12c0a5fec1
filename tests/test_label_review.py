"""Keyboard review in a real headless chromium: simulation proposals imported with one key,
then accepted, deleted, moved and undone one key press each; the journal records every
decision. The pure ordering helpers are tested without a browser."""

from __future__ import annotations

from pathlib import Path

import pytest

from cadon_viz.label.review import (
    KEYS,
    key_script,
    next_image_with_proposals,
    next_proposal,
    proposals,
)
from cadon_viz.label.schema import load_schema
from cadon_viz.label.store import JOURNAL, Label, LabelKey, LabelStore
from cadon_viz.testing import CHROMIUM, LabelDriver, Server

SCHEMA = Path(__file__).resolve().parents[1] / "labelling" / "schemas" / "shipped.yaml"


def test_proposals_are_reviewed_in_schema_order_then_the_next_image():
    schema = load_schema(SCHEMA)
    can = schema.category("can").keypoints
    sim = "simulation"
    labels = {LabelKey("a", 0, 2, can[3]): Label("can", 1, 1, 2, sim),
              LabelKey("a", 0, 2, can[1]): Label("can", 1, 1, 2, sim),
              LabelKey("a", 0, 1, can[5]): Label("can", 1, 1, 2, "reviewer"),
              LabelKey("a", 0, 3, can[0]): Label("can", 1, 1, 2, sim)}
    order = [LabelKey("a", 0, 2, can[1]), LabelKey("a", 0, 2, can[3]),
             LabelKey("a", 0, 3, can[0])]
    assert next_proposal(labels, schema, None) == order[0]
    assert next_proposal(labels, schema, order[0]) == order[1]
    assert next_proposal(labels, schema, order[2]) == order[0]  # wraps
    assert next_proposal(labels, schema, LabelKey("a", 0, 1, can[5])) == order[0]
    images = [("a", 0), ("b", 0), ("c", 0)]
    labels[LabelKey("c", 0, 1, can[0])] = Label("can", 1, 1, 2, sim)
    assert next_image_with_proposals(labels, images, ("a", 0)) == ("c", 0)
    assert next_image_with_proposals(labels, images, ("c", 0)) == ("a", 0)
    # proposals: only objects seen in the frame, never over an existing label
    sims = {LabelKey("a", 0, 2, can[0]): Label("can", 1, 1, 2, sim),
            LabelKey("a", 0, 2, can[1]): Label("can", 1, 1, 2, sim),
            LabelKey("a", 0, 4, can[0]): Label("can", 1, 1, 1, sim)}
    have = {LabelKey("a", 0, 2, can[1]): Label("can", 3, 3, 2, "reviewer")}
    assert list(proposals(sims, have, {1, 2})) == [LabelKey("a", 0, 2, can[0])]
    script = key_script(KEYS)
    assert "'Enter':'Accept & next'" in script and "'ArrowLeft':'←'" in script


@pytest.mark.browser
@pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian chromium at /usr/bin/chromium")
def test_keyboard_review_in_a_real_browser(tiny_sim, tmp_path):
    from playwright.sync_api import sync_playwright

    from cadon_viz.testing import launch_chromium

    out = tmp_path / "review"
    server = Server(tiny_sim, SCHEMA, out, annotator="reviewer")
    store = LabelStore(out)
    try:
        with sync_playwright() as p:
            browser = launch_chromium(p)
            d = LabelDriver(browser, server.url)
            d.choose("Image", "clutter_000 / 000000")

            def press(key: str) -> int:
                before = d.saved_serial()
                d.page.keyboard.press(key)
                return d.wait_saved(before)

            press("i")
            proposals = {k: v for k, v in store.labels().items() if v.annotator == "simulation"}
            assert proposals and {k.frame for k in proposals} == {0}
            press("Enter")  # accept
            accepted = [k for k in proposals if store.get(k).annotator == "reviewer"]
            assert len(accepted) == 1
            first = accepted[0]
            assert (store.get(first).u, store.get(first).v) == (proposals[first].u,
                                                                 proposals[first].v)
            pending = [k for k, v in store.labels().items() if v.annotator == "simulation"]
            press("x")  # delete the next one
            deleted = set(pending) - set(store.labels())
            assert len(deleted) == 1
            pending = [k for k, v in store.labels().items() if v.annotator == "simulation"]
            press("ArrowRight")  # move the next one a pixel right
            moved = [k for k in pending if store.get(k).annotator == "reviewer"]
            assert len(moved) == 1
            assert store.get(moved[0]).u == pytest.approx(proposals[moved[0]].u + 1.0)
            press("z")  # undo the move
            assert store.get(moved[0]).annotator == "simulation"
            size = (out / JOURNAL).stat().st_size
            assert d.page.evaluate("""() => { const i = [...document.querySelectorAll('input')]
                .find(e => e.value === 'reviewer'); if (i) i.focus(); return !!i; }""")
            d.page.keyboard.type("x")  # typed into the annotator's name: no delete
            d.page.wait_for_timeout(1000)
            assert (out / JOURNAL).stat().st_size == size
            d.page.keyboard.press("Backspace")
            d.page.evaluate("() => document.activeElement.blur()")
            left = sum(v.annotator == "simulation" for v in store.labels().values())
            for _ in range(left):
                press("Enter")
            assert not any(v.annotator == "simulation" for v in store.labels().values())
            d.wait_text("No proposals left to review")
            browser.close()
    finally:
        server.stop()
    lines = (out / JOURNAL).read_text().splitlines()
    # one line per imported proposal, then one per key press: accept, delete, move, undo, rest
    assert len(lines) == len(proposals) + 4 + left
