"""The browser app in a real headless chromium: serve it, open a page, wait for what the page
shows, and click an image pixel on the viser canvas (the mapping from a world point to a
page position). Used by the app's browser tests, bench/click_latency.py and
scripts/screenshots.py."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from cadon_viz.data.scene import Dataset
from cadon_viz.testing.browser import VIEWPORT, free_port, hide_notifications
from cadon_viz.viz.image_plane import uv_to_world


def world_to_canvas(camera, point: np.ndarray, box: dict) -> tuple[float, float]:
    """Page coordinates of a world point as the browser's camera (state reported back by
    the client: pose, vertical fov, aspect) draws it on the canvas at ``box``."""
    R = _quat_to_matrix(np.asarray(camera.wxyz, np.float64))
    p = R.T @ (np.asarray(point, np.float64) - np.asarray(camera.position, np.float64))
    f = (box["height"] / 2) / np.tan(camera.fov / 2)
    u = box["width"] / 2 + f * p[0] / p[2]
    v = box["height"] / 2 + f * p[1] / p[2]
    return box["x"] + u, box["y"] + v


def _quat_to_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


# --------------------------------------------------------------------------- browser steps


def open_page(app, browser, viewport=None):
    """A new page and the server session of its client."""
    before = set(app.sessions())
    page = browser.new_page(viewport=viewport or VIEWPORT)
    page.goto(app.url)
    # generous: a loaded 2-core machine (CI beside other work) can take long to start WebGL
    deadline = time.monotonic() + 120
    while not (set(app.sessions()) - before):
        if time.monotonic() > deadline:
            raise TimeoutError("the page did not connect")
        time.sleep(0.05)
    session = app.sessions()[max(set(app.sessions()) - before)]
    page.wait_for_selector("canvas", timeout=120_000)
    hide_notifications(page)
    return page, session


def wait_text(page, text: str, timeout: float = 60_000) -> None:
    page.wait_for_function("t => document.body.innerText.includes(t)", arg=text, timeout=timeout)


def wait_camera(session, position, timeout: float = 60.0) -> None:
    """Waits until the browser reports the camera at ``position`` (it reports after moving)."""
    deadline = time.monotonic() + timeout
    cam = session.client.camera
    while time.monotonic() < deadline:
        if cam.image_width > 0 and np.allclose(cam.position, position, atol=1e-3):
            time.sleep(0.3)  # one more frame so the canvas shows that pose
            return
        time.sleep(0.05)
    raise TimeoutError(f"camera did not reach {position}, is at {cam.position}")


def show_match(page, session):
    session.show("Match")
    wait_camera(session, session.client.camera.position)
    wait_text(page, "Click a pixel of the source image.")


@contextmanager
def match_page(app, browser) -> Iterator:
    """``(page, session)`` of a new page showing the Match panel; the page closes after."""
    page, session = open_page(app, browser)
    try:
        show_match(page, session)
        yield page, session
    finally:
        page.close()


def canvas_click(page, session, u: int, v: int) -> None:
    box = page.locator("canvas").first.bounding_box()
    x, y = world_to_canvas(session.client.camera, uv_to_world(session.match.source_plane, u, v),
                           box)
    page.mouse.click(x, y)


@contextmanager
def served(dataset: Dataset, graph=None) -> Iterator:
    """The browser app over ``dataset`` with the stand-in models, on a free loopback port."""
    from cadon_viz.viz.app import App
    from cadon_viz.viz.context import AppContext
    from cadon_viz.viz.models import standin_models

    app = App(AppContext.create(dataset, standin_models(), graph=graph), host="127.0.0.1",
              port=free_port())
    try:
        yield app
    finally:
        app.stop()
