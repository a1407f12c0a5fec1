"""Descriptor colours in a real headless chromium, on the demo path (the `tiny` preset)
with the shipped checkpoints: the Match panel's descriptor view shows the source and both
targets for every model side by side, and the Scenes panel paints the reconstruction in a
model's descriptor colours."""

from __future__ import annotations

import shutil
import time

import cv2
import numpy as np
import pytest

from cadon_viz.demo import REPO, prepare_demo, shipped_checkpoints, start_app
from cadon_viz.testing import (
    CHROMIUM,
    canvas_click,
    free_port,
    open_page,
    show_match,
    wait_camera,
    wait_text,
)
from cadon_viz.viz.projections import projection_path

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian chromium at /usr/bin/chromium"),
]


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("demo_colours")
    assert prepare_demo(tmp / "demo", preset="tiny", seed=0, progress=False) == 0
    shipped = tmp / "checkpoints"
    shipped.mkdir()
    for path in shipped_checkpoints(REPO / "checkpoints"):
        stem = path.with_suffix("")
        for extra in (path, stem.with_suffix(".json"), projection_path(stem)):
            if extra.is_file():
                shutil.copy(extra, shipped / extra.name)
    app = start_app(tmp / "demo", shipped, port=free_port())
    yield app
    app.stop()



def _rgb(png: bytes) -> np.ndarray:
    return cv2.cvtColor(cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR),
                        cv2.COLOR_BGR2RGB)


def _cell_state(page, row: str, model: str) -> dict:
    return page.evaluate(
        """([row, model]) => {
            const cell = document.querySelector(
                `[data-descriptor-cell="${row}/${model}"]`);
            if (!cell) return null;
            const pic = cell.querySelector('[role=img]');
            const box = pic.getBoundingClientRect();
            return {background: getComputedStyle(pic).backgroundImage, cls: pic.className,
                    width: box.width, height: box.height, marker: !!pic.querySelector('svg')};
        }""", [row, model])


def test_match_shows_descriptor_colours_of_source_and_both_targets(app, browser):
    page, session = open_page(app, browser, {"width": 1400, "height": 850})
    try:
        match = session.match
        models = [m.name for m in app.ctx.models]
        assert len(models) == len(shipped_checkpoints(REPO / "checkpoints")) >= 2
        clutter = [k for k in app.ctx.frame_keys() if k[0].startswith("clutter")]
        match.set_targets(clutter[:2])
        assert len(match.targets) == 2
        show_match(page, session)
        match.set_view("descriptors")
        rows = ["source", "t1", "t2"]
        page.wait_for_function("n => document.querySelectorAll('[data-descriptor-row]')"
                               ".length >= n", arg=len(rows), timeout=60_000)
        for row in rows:
            for name in models:
                state = _cell_state(page, row, name)
                assert state is not None, (row, name)
                assert state["background"].startswith('url("data:image/jpeg;base64,')
                assert state["width"] > 40 and state["height"] > 20
        # models side by side: one row's cells share their top edge
        tops = page.evaluate("""() => [...document.querySelectorAll(
            '[data-descriptor-row="t1"] [role=img]')].map(e => e.getBoundingClientRect().top)""")
        assert len(tops) == len(models) and max(tops) - min(tops) < 1
        # the pictures are coloured: not flat, and not the frame's own picture
        cell = page.locator(f'[data-descriptor-cell="t1/{models[0]}"] [role=img]')
        cell.scroll_into_view_if_needed()
        shot = _rgb(cell.screenshot())
        assert len(np.unique(shot.reshape(-1, 3) // 16, axis=0)) > 10
        # a click marks the clicked pixel in the source row and each model's match
        mask = app.ctx.frames.get(match.source).mask
        rows_, cols_ = mask.nonzero()
        canvas_click(page, session, int(cols_.mean()), int(rows_.mean()))
        wait_text(page, "Click 1:", timeout=60_000)
        deadline = time.monotonic() + 30
        while not all(_cell_state(page, r, n)["marker"] for r in rows for n in models):
            assert time.monotonic() < deadline, "the click's markers never showed"
            time.sleep(0.1)
        # object-masked: the same cells switch to the masked classes
        match.set_view("descriptors", masked=True)
        deadline = time.monotonic() + 30
        while not all(_cell_state(page, r, n)["cls"].endswith("-obj")
                      for r in rows for n in models):
            assert time.monotonic() < deadline, "the object-masked view never showed"
            time.sleep(0.1)
        # colours came from the projections shipped beside the checkpoints: read, not fitted
        store = app.ctx.descriptors.projections
        assert store.loads == dict.fromkeys(models, 1) and store.fits == dict.fromkeys(models, 0)
        # back to the heatmap: the rows hide, the match pictures show again
        match.set_view("heatmap")
        page.wait_for_function("""() => {
            const row = document.querySelector('[data-descriptor-row]');
            return (!row || row.offsetParent === null)
                && document.querySelectorAll('img[data-match="heat"]').length >= 2;
        }""", timeout=30_000)
    finally:
        page.close()


def test_scenes_shows_the_reconstruction_in_descriptor_colours(app, browser):
    page, session = open_page(app, browser, {"width": 1400, "height": 850})
    try:
        scenes = session.scenes
        scene = next(s.name for s in app.ctx.dataset if s.mesh_path is not None)
        scenes.select_scene(scene)
        session.show("Scenes")
        wait_camera(session, session.client.camera.position)
        scenes.show_cloud.value = False  # only the mesh changes colour below
        time.sleep(2.0)
        canvas = page.locator("canvas").first
        before = _rgb(canvas.screenshot())
        model = app.ctx.models[0].name
        scenes.set_colours(model)
        wait_text(page, "descriptors (each vertex", timeout=60_000)
        time.sleep(2.0)
        after = _rgb(canvas.screenshot())
        changed = np.abs(after.astype(int) - before.astype(int)).max(axis=2) > 40
        assert changed.mean() > 0.01, f"only {changed.mean():.4f} of the view changed"
        # the mesh drawn is the fused descriptor colours, averaged over the scene's frames
        mesh = app.ctx.mesh(scene, 40_000)
        fused = app.ctx.descriptors.mesh_colours(scene, model, mesh.vertices)
        assert (~np.isclose(fused, 0.5).all(axis=1)).mean() > 0.5  # most vertices seen
        scenes.set_colours(None)
        assert scenes.colour_dropdown.value.startswith("picture")
    finally:
        page.close()
