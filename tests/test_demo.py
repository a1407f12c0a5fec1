"""README's first command, end to end on the `tiny` preset: the demo prepares its data,
the app serves the shipped-style checkpoint, the page loads, and a click gives a match."""

from __future__ import annotations

import shutil
import time

import pytest

from cadon_viz.data import Dataset
from cadon_viz.demo import prepare_demo, shipped_checkpoints, start_app
from cadon_viz.model.network import NetworkConfig
from cadon_viz.testing import (
    CHROMIUM,
    canvas_click,
    free_port,
    launch_chromium,
    open_page,
    show_match,
    wait_text,
)
from cadon_viz.train.config import TrainConfig
from cadon_viz.train.loop import run_training

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian chromium at /usr/bin/chromium"),
]


def test_demo_path_serves_a_model_and_a_click_matches(tmp_path):
    data = tmp_path / "demo"
    assert prepare_demo(data, preset="tiny", seed=0, progress=False) == 0
    assert prepare_demo(data, preset="tiny", seed=0, progress=False) == 0  # second run: reuse
    assert all(s.mesh_path is not None for s in Dataset.open(data))

    # a checkpoint laid out as checkpoints/ ships them: name.safetensors + name.json
    run = run_training(data, tmp_path / "run", "don", TrainConfig(
        iterations=1, network=NetworkConfig(backbone="resnet18", imagenet=False)),
        progress=False)
    shipped = tmp_path / "checkpoints"
    shipped.mkdir()
    shutil.copy(run.model_path.with_suffix(".safetensors"), shipped / "don_tiny.safetensors")
    shutil.copy(run.model_path.with_suffix(".json"), shipped / "don_tiny.json")
    assert [p.name for p in shipped_checkpoints(shipped)] == ["don_tiny.safetensors"]

    app = start_app(data, shipped, port=free_port())
    try:
        assert app.url.startswith("http://127.0.0.1:")
        from playwright.sync_api import sync_playwright

        with sync_playwright() as p:
            browser = launch_chromium(p)
            page, session = open_page(app, browser)
            show_match(page, session)
            keys = [session.match.source, *session.match.targets]
            deadline = time.monotonic() + 120  # descriptors of the selected images
            while any(app.ctx.descriptors.peek(k, m.name) is None
                      for k in keys for m in app.ctx.models):
                assert time.monotonic() < deadline, "descriptors never became ready"
                time.sleep(0.1)
            canvas_click(page, session, 30, 20)
            wait_text(page, "Click 1:", timeout=60_000)
            results = session.match.last_results
            assert results and all(r.uv[0] >= 0 for r in results)
            assert {r.model for r in results} == {m.name for m in app.ctx.models}
            browser.close()
    finally:
        app.stop()
