"""The Match panel's "Object context in clutter": in multi-object targets the match is the
object context search's (:mod:`cadon_viz.model.context`), made from cached descriptors."""

from __future__ import annotations

import time

import numpy as np
import pytest
import torch

from cadon_viz.data import layout
from cadon_viz.data.files import atomic_write_yaml
from cadon_viz.data.scene import Dataset, ObjectInfo, SceneMeta
from cadon_viz.model.context import context_image, context_match, likeness_image
from cadon_viz.testing import make_dataset, match_page, served, wait_text
from cadon_viz.viz.cache import FrameRecord, RegionIndex
from cadon_viz.viz.matching import match_one


def _record(width: int) -> FrameRecord:
    return FrameRecord(("s", 0), np.zeros((1, width, 3), np.uint8),
                       np.ones((1, width), np.float32), np.ones((1, width), bool), np.eye(3),
                       np.eye(4))


def test_the_context_moves_the_app_match_and_keeps_to_the_region():
    target = torch.full((1, 1, 24), 10.0)
    target[0, 0, 2:10] = torch.linspace(0.0, 0.7, 8)  # the clicked kind of object
    target[0, 0, 14:22] = 5.0
    target[0, 0, 17] = 0.33  # a look-alike pixel on another object
    context = context_image(likeness_image(target, torch.linspace(0.0, 0.7, 8)[:, None]), 2)
    query, rec = torch.tensor([0.33]), _record(24)
    assert match_one("m", query, rec, target, (0, 0), 0.25).uv == (17, 0)
    moved = match_one("m", query, rec, target, (0, 0), 0.25, context=(context, 2.0))
    assert moved.uv == (5, 0) and moved.distance == pytest.approx(0.03, abs=1e-6)
    region = RegionIndex(object(), np.arange(14, 22), 24)  # the search above the table
    kept = match_one("m", query, rec, target, (0, 0), 0.25, index=region,
                     context=(context, 2.0))
    assert kept.uv == (17, 0)


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    root = tmp_path_factory.mktemp("ds")
    make_dataset(root, n_scenes=3, n_frames=4, mesh=False)
    clutter = Dataset.open(root).scenes[2]  # one scene becomes a clutter scene
    meta = SceneMeta("multi_object", (ObjectInfo(1, "sphere_2", "sphere"),))
    atomic_write_yaml(layout.scene_meta_path(clutter.path), meta.to_dict())
    with served(Dataset.open(root)) as app:
        yield app


@pytest.mark.browser
def test_object_context_matches_clutter_targets_only(app, browser):
    with match_page(app, browser) as (page, session):
        match, ctx = session.match, app.ctx
        clutter = [k for k in ctx.frame_keys() if ctx.contexts.is_clutter(k)]
        single = next(k for k in ctx.frame_keys() if not ctx.contexts.is_clutter(k)
                      and k[0] != match.source[0])
        match.set_targets([clutter[0], single])
        deadline = time.monotonic() + 120
        while any(ctx.descriptors.peek(k, m.name) is None
                  for k in (match.source, *match.targets) for m in ctx.models):
            assert time.monotonic() < deadline, "descriptors never cached"
            time.sleep(0.1)
        pixels = [(80, 60), (40, 30), (120, 90), (100, 50), (60, 85), (20, 100)]
        plain = {p: {(r.target, r.model): r.uv for r in match.click(p)} for p in pixels}
        clicks = match.clicks
        match.context_checkbox.value = True
        wait_text(page, "Object context in clutter")
        deadline = time.monotonic() + 30
        while match.clicks == clicks:  # the option re-runs the last click
            assert time.monotonic() < deadline, "the option did not re-run the click"
            time.sleep(0.1)
        moved = 0
        for pixel in pixels:
            for res in match.click(pixel):
                key = next(k for k in match.targets if ctx.frames.get(k).label == res.target)
                before = plain[pixel][(res.target, res.model)]
                if key == single:
                    assert res.uv == before
                    continue
                desc = ctx.descriptors.peek(key, res.model)
                query = ctx.descriptors.peek(match.source, res.model)[:, pixel[1], pixel[0]]
                squared = ((desc - query[:, None, None]) ** 2).sum(0).numpy()
                image = ctx.contexts.get(match.source, key, res.model)
                assert res.uv == context_match(squared, image, ctx.contexts.settings.weight)
                moved += res.uv != before
        assert moved > 0  # the search did change some clutter matches
