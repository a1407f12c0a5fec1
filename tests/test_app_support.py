"""Shared helpers of the app tests and bench/click_latency.py (this module holds no tests):
a small synthetic dataset with meshes and a graph, a headless chromium, and the
mapping from a world point to a click position on the viser canvas."""

from __future__ import annotations

import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from cadon_viz.data import layout
from cadon_viz.data.files import atomic_write_yaml
from cadon_viz.data.scene import Dataset, ObjectInfo, SceneMeta
from cadon_viz.viz.pure import uv_to_world

from synthetic import write_sphere_scene

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
]
CATEGORIES = ("ball", "orb")
VIEWPORT = {"width": 1280, "height": 800}


def make_dataset(
    root: Path, n_scenes: int = 3, width: int = 160, height: int = 120, n_frames: int = 6,
    mesh: bool = True, voxel_size: float = 0.01,
) -> Dataset:
    """Sphere sequences of alternating categories on a floor, with TSDF meshes."""
    from cadon_viz.recon.tsdf import TSDFConfig, reconstruct_scene

    root = Path(root)
    for i in range(n_scenes):
        scene_dir = root / f"seq_{i:02d}"
        write_sphere_scene(scene_dir, n_frames=n_frames, width=width, height=height,
                           radius=0.08 + 0.015 * i, floor_z=-0.12)
        cat = CATEGORIES[i % len(CATEGORIES)]
        meta = SceneMeta(objects=(ObjectInfo(1, f"{cat}_{i}", cat),))
        atomic_write_yaml(layout.scene_meta_path(scene_dir), meta.to_dict())
    ds = Dataset.open(root)
    if mesh:
        for scene in ds:
            reconstruct_scene(scene, TSDFConfig(voxel_size=voxel_size))
    return Dataset.open(root)


def make_graph(ds: Dataset):
    """A similarity graph over the dataset's scenes from raw downscaled-pixel features."""
    import cv2

    from cadon_viz.graph.similarity import GraphConfig, build_similarity_graph

    feats, seq = [], []
    for i, scene in enumerate(ds):
        for frame in scene.frames:
            rgb = np.where(frame.mask()[..., None], frame.rgb(), 0)
            feats.append(cv2.resize(rgb, (8, 6), interpolation=cv2.INTER_AREA).ravel() / 255.0)
            seq.append(i)
    labels = [s.meta.objects[0].category for s in ds]
    objects = [s.meta.objects[0].object for s in ds]
    config = GraphConfig(n_local=2, n_global=4, local_iters=5, global_sample_iters=5)
    return build_similarity_graph(np.asarray(feats, np.float32), np.asarray(seq),
                                  names=[s.name for s in ds], labels=labels, objects=objects,
                                  config=config, featuriser="raw")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def launch_chromium(playwright):
    return playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)


def hide_notifications(page) -> None:
    """Hides viser's toasts (e.g. 'software WebGL rendering') so screenshots are clean."""
    page.add_style_tag(content=".mantine-Notifications-root { display: none !important; }")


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


def canvas_click(page, session, u: int, v: int) -> None:
    box = page.locator("canvas").first.bounding_box()
    x, y = world_to_canvas(session.client.camera, uv_to_world(session.match.source_plane, u, v),
                           box)
    page.mouse.click(x, y)


@contextmanager
def served(dataset: Dataset, graph=None) -> Iterator:
    """The browser app over ``dataset`` with the stand-in models, on a free loopback port."""
    from cadon_viz.viz.app import App, AppContext
    from cadon_viz.viz.models import standin_models

    app = App(AppContext.create(dataset, standin_models(), graph=graph), host="127.0.0.1",
              port=free_port())
    try:
        yield app
    finally:
        app.stop()
