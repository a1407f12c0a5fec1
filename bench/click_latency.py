"""Click-to-match latency of the browser app at 640x480.

Builds its own dataset (two analytic sphere sequences at 640x480 with TSDF
meshes), serves it with two models side by side (an untrained ResNet-18 Dense
Object Net with D = 5, and the colour stand-in) and one target image, then
clicks the source image in a real headless chromium.

Measures:
    server: from the click callback's start (the click event has arrived) to the
        updated target images, markers and text handed to the websocket (flushed).
    browser: in the page's own clock, from the pointer going down on the source
        image to the first animation frame after every updated match picture (one
        per target and model, in the control panel: the target, a CSS background
        sent once per selection, with the click's heatmap stretched over it and a
        crosshair) has loaded its heatmap, i.e. the frame that paints them.
    browser_text: the same start to the click's result text appearing in the page
        (it travels in the same message batch as the pictures, and shows sooner).
    The markers on the 3D wall follow in a second batch and are not timed here.

Targets: server p95 <= 30 ms, browser p95 <= 150 ms on 2 cores. The last stdout
line is one JSON object.

Usage:
    .venv/bin/python bench/click_latency.py [--clicks 120]
"""

from __future__ import annotations

import json
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro


@dataclass(frozen=True)
class ClickLatencyBenchConfig:
    """Options of the click-latency benchmark."""

    clicks: int = 120
    """Timed clicks (a p95 of 120 rests on its 6 slowest)."""
    threads: int = 1
    """Torch threads (as serve)."""


# Page hooks: the pointer-down time, the load (decoded, ready to paint) of the heatmap
# layer of every match picture, and the first animation frame after them.
_PAGE_HOOKS = """
window.__lat = {down: 0, loads: [], frames: [], text: {}};
const L = window.__lat;
document.addEventListener('pointerdown', () => {
  L.down = performance.now(); L.loads = []; L.frames = [];
}, true);
document.addEventListener('load', (e) => {  // load does not bubble: caught on the way down
  const img = e.target;
  if (img.tagName === 'IMG' && img.dataset.match) L.loads.push(performance.now());
}, true);
function tick(now) {
  if (L.down > 0) L.frames.push(performance.now());
  requestAnimationFrame(tick);
}
requestAnimationFrame(tick);
new MutationObserver(() => {
  const m = document.body.innerText.match(/Click (\\d+):/);
  if (m && !(m[1] in L.text)) L.text[m[1]] = performance.now();
}).observe(document, {subtree: true, childList: true, characterData: true});
"""


def _models():
    import torch

    from cadon_viz.model.infer import DescriptorModel
    from cadon_viz.model.network import DenseObjectNet, NetworkConfig
    from cadon_viz.viz.models import ColourModel, NamedModel

    torch.manual_seed(0)
    net = DenseObjectNet(NetworkConfig(backbone="resnet18", descriptor_dim=5, imagenet=False))
    don = DescriptorModel.wrap(net, "cpu")
    return [NamedModel("don-untrained", don, kernel=0.25), NamedModel("colour", ColourModel(), 0.1)]


def main() -> None:
    args = tyro.cli(ClickLatencyBenchConfig, description=__doc__.splitlines()[0])
    import torch

    torch.set_num_threads(args.threads)

    from playwright.sync_api import sync_playwright

    from cadon_viz.testing import (
        free_port,
        hide_notifications,
        launch_chromium,
        make_dataset,
        world_to_canvas,
    )
    from cadon_viz.viz.app import App
    from cadon_viz.viz.context import AppContext
    from cadon_viz.viz.image_plane import uv_to_world

    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        ds = make_dataset(Path(tmp) / "ds", n_scenes=2, width=640, height=480, n_frames=4,
                          voxel_size=0.006)
        print(f"dataset: {time.perf_counter() - t:.1f} s", flush=True)
        app = App(AppContext.create(ds, _models()), host="127.0.0.1", port=free_port())
        try:
            with sync_playwright() as p:
                browser = launch_chromium(p)
                page = browser.new_page(viewport={"width": 1280, "height": 800})
                page.add_init_script(_PAGE_HOOKS)
                page.goto(app.url)
                session = app.wait_for_sessions(1, timeout=60)[0]
                page.wait_for_selector("canvas", timeout=60_000)
                hide_notifications(page)
                t = time.perf_counter()
                session.show("Match")  # describes source and target (not timed)
                print(f"describe + layout: {time.perf_counter() - t:.1f} s", flush=True)
                page.wait_for_function(
                    "t => document.body.innerText.includes(t)",
                    arg="Click a pixel of the source image.", timeout=60_000)
                cam = session.client.camera
                time.sleep(2.0)
                match = session.match
                shown: dict = {}
                rng = np.random.default_rng(0)
                browser_ms, text_ms = [], []
                box = page.locator("canvas").first.bounding_box()
                for i in range(args.clicks + 3):
                    u, v = int(rng.integers(20, 620)), int(rng.integers(20, 460))
                    x, y = world_to_canvas(cam, uv_to_world(match.source_plane, u, v), box)
                    n = match.clicks + 1
                    page.mouse.click(x, y)
                    page.wait_for_function("t => document.body.innerText.includes(t)",
                                           arg=f"Click {n}:", timeout=30_000, polling=5)
                    # Match pictures that differ from the last click's; an unchanged one
                    # is not sent again.
                    now = {(r.target, r.model): (r.uv, r.heat) for r in match.last_results}
                    need = sum(k not in shown or shown[k][0] != uv
                                   or not np.array_equal(shown[k][1], heat)
                                   for k, (uv, heat) in now.items())
                    shown = now
                    page.wait_for_function(
                        "n => window.__lat.loads.length >= n && window.__lat.frames.length > 0"
                        " && window.__lat.frames.at(-1) > window.__lat.loads[n - 1]",
                        arg=max(need, 1), timeout=30_000, polling=5) if need else None
                    lat = page.evaluate("window.__lat")
                    if i >= 3 and need:  # warm-up clicks are not counted
                        drawn = next(t for t in lat["frames"] if t > lat["loads"][need - 1])
                        browser_ms.append(drawn - lat["down"])
                    if i >= 3:
                        text_ms.append(lat["text"][str(n)] - lat["down"])
                server_ms = list(match.latencies_ms)[3:]
                browser.close()
        finally:
            app.stop()
    s, b, bt = np.asarray(server_ms), np.asarray(browser_ms), np.asarray(text_ms)
    result = {
        "server_p50_ms": round(float(np.percentile(s, 50)), 2),
        "server_p95_ms": round(float(np.percentile(s, 95)), 2),
        "browser_p50_ms": round(float(np.percentile(b, 50)), 2),
        "browser_p95_ms": round(float(np.percentile(b, 95)), 2),
        "browser_text_p50_ms": round(float(np.percentile(bt, 50)), 2),
        "browser_text_p95_ms": round(float(np.percentile(bt, 95)), 2),
        "clicks": len(b),
        "resolution": "640x480",
        "models": 2,
        "targets": 1,
        "server_target_met": bool(np.percentile(s, 95) <= 30.0),
        "browser_target_met": bool(np.percentile(b, 95) <= 150.0),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
