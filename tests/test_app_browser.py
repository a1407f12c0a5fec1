"""The app in a real headless chromium (Debian's, driven by playwright).

Clicks on the source image are real mouse clicks on the viser canvas: the test
projects the world point of a chosen source pixel through the camera pose the
browser reported back, clicks there, and viser's own click path delivers the
ray to the server. The known-answer stand-in models then say exactly where the
match marker must be.
"""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from cadon_viz.testing import (
    CHROMIUM,
    canvas_click,
    free_port,
    make_dataset,
    make_graph,
    match_page,
    open_page,
    show_match,
    wait_camera,
    wait_text,
)
from cadon_viz.viz.app import App
from cadon_viz.viz.context import AppContext
from cadon_viz.viz.image_plane import uv_to_world
from cadon_viz.viz.models import standin_models

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian chromium at /usr/bin/chromium"),
]


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    ds = make_dataset(tmp_path_factory.mktemp("ds"), n_scenes=3, n_frames=6)
    app = App(AppContext.create(ds, standin_models(), graph=make_graph(ds)),
              host="127.0.0.1", port=free_port())
    yield app
    app.stop()



def _not_blank(png: bytes) -> bool:
    import cv2

    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    left = img[:, : img.shape[1] * 2 // 3]  # the 3D view (the control panel is on the right)
    colours = np.unique(left.reshape(-1, 3) // 16, axis=0)
    return float(left.std()) > 10 and len(colours) > 20


def _png(png: bytes) -> np.ndarray:
    return cv2.cvtColor(cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR),
                        cv2.COLOR_BGR2RGB)


def test_page_loads_and_scene_renders(app, browser):
    page, session = open_page(app, browser)
    try:
        wait_text(page, "seq_00: 6 frames")
        wait_camera(session, session.client.camera.position)
        time.sleep(1.0)
        assert _not_blank(page.screenshot())
    finally:
        page.close()


def test_canvas_click_puts_marker_on_known_answer(app, browser):
    with match_page(app, browser) as (page, session):
        match = session.match
        computed = app.ctx.descriptors.computed
        src = app.ctx.frames.get(match.source)
        rows, cols = np.nonzero(src.mask)
        u, v = int(cols[len(cols) // 3]), int(rows[len(rows) // 3])  # a pixel on the sphere
        canvas_click(page, session, u, v)
        wait_text(page, "Click 1:")
        assert match.last_pixel is not None
        assert abs(match.last_pixel[0] - u) <= 1 and abs(match.last_pixel[1] - v) <= 1
        pu, pv = match.last_pixel
        by_model = {r.model: r for r in match.last_results}
        # Position model: the match of (u, v) is (u, v) in any same-size image.
        assert by_model["position"].uv == (pu, pv)
        wait_text(page, f"position: match ({pu}, {pv})")
        _, plane = match._cells[(0, "position")]
        marker = match._markers[(0, "position")]
        assert np.allclose(marker.position, uv_to_world(plane, pu, pv, 0.01), atol=1e-6)
        # Colour model: a target pixel of nearest colour (flat colours tie: any of them).
        tgt = app.ctx.frames.get(match.targets[0])
        d = np.linalg.norm(tgt.rgb / 255.0 - src.rgb[pv, pu] / 255.0, axis=-1)
        col, row = by_model["colour"].uv
        assert d[row, col] == pytest.approx(d.min(), abs=1e-6)
        wait_text(page, f"colour: match ({col}, {row})")
        assert by_model["position"].point_world is not None
        # The panel's match picture, as the browser draws it, is the heatmap blended over
        # the target with the marker (the server's own composition), not the plain target.
        figure = page.locator('figure[data-caption="target 1, position"] > div')
        page.wait_for_function(
            "() => [...document.querySelectorAll('img[data-match]')].every(i => i.complete)")
        shot = _png(figure.screenshot())
        size = (shot.shape[1], shot.shape[0])
        want = cv2.resize(by_model["position"].image, size, interpolation=cv2.INTER_AREA)
        plain = cv2.resize(tgt.rgb, size, interpolation=cv2.INTER_AREA)
        assert np.abs(shot.astype(int) - want).mean() < 12
        assert np.abs(shot.astype(int) - plain).mean() > 20
        assert app.ctx.descriptors.computed == computed  # the click never ran a model


def test_switching_scenes(app, browser):
    page, session = open_page(app, browser)
    try:
        wait_text(page, "seq_00: 6 frames")
        page.locator("input[value='seq_00']").first.click()
        page.get_by_role("option", name="seq_02").click()
        wait_text(page, "seq_02: 6 frames")
        assert session.scenes.scene_name == "seq_02"
        session.scenes.select_frame(3)
        wait_text(page, "seq_02 / 000003")
    finally:
        page.close()


def test_two_clients_do_not_disturb_each_other(app, browser):
    page_a, a = open_page(app, browser)
    page_b, b = open_page(app, browser)
    try:
        assert a is not b
        b.scenes.select_scene("seq_01")
        wait_text(page_b, "seq_01: 6 frames")
        assert a.scenes.scene_name == "seq_00"
        assert "seq_01: 6 frames" not in page_a.inner_text("body")
        show_match(page_a, a)
        show_match(page_b, b)
        b.match.set_source(("seq_01", 2))
        a.match.click((30, 40))
        b.match.click((90, 20))
        wait_text(page_a, "source pixel (30, 40)")
        wait_text(page_b, "source pixel (90, 20)")
        assert "(90, 20)" not in page_a.inner_text("body")
        assert "(30, 40)" not in page_b.inner_text("body")
        assert a.match.source == ("seq_00", 0) and b.match.source == ("seq_01", 2)
    finally:
        page_a.close()
        page_b.close()
