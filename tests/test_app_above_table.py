"""The Match panel's "Search above the table": matches only among the pixels standing above
the table plane of the target's depth (no labels), precomputed off the click path."""

from __future__ import annotations

import time

import numpy as np
import pytest
import torch
from test_data_foreground import K, tilted_table

from cadon_viz.data.foreground import foreground_mask
from cadon_viz.testing import make_dataset, match_page, served, wait_text
from cadon_viz.viz.cache import FrameRecord, above_table_index
from cadon_viz.viz.matching import match_one


def test_the_region_search_finds_the_nearest_pixel_above_the_table():
    depth, box = tilted_table()
    height, width = depth.shape
    rec = FrameRecord(("s", 0), np.zeros((height, width, 3), np.uint8), depth.astype(np.float32),
                      box, K, np.eye(4))
    desc = torch.zeros(2, height, width)
    desc[0] = 5.0  # every pixel far from the query ...
    desc[:, 2, 3] = 0.0  # ... but one on the table, the best match overall
    desc[0, 25, 40] = 1.0  # and the nearest pixel of the box
    index = above_table_index(desc, rec)
    assert set(index.flat.tolist()) == set(np.flatnonzero(box).tolist())
    query = torch.zeros(2)
    plain = match_one("m", query, rec, desc, (0, 0), 0.25)
    above = match_one("m", query, rec, desc, (0, 0), 0.25, index=index)
    assert plain.uv == (3, 2) and above.uv == (40, 25)
    assert above.distance == pytest.approx(1.0)


def test_an_empty_region_falls_back_to_the_whole_image():
    depth = np.zeros((6, 8), np.float32)  # no depth at all: nothing stands above a table
    rec = FrameRecord(("s", 0), np.zeros((6, 8, 3), np.uint8), depth, np.zeros((6, 8), bool),
                      K, np.eye(4))
    desc = torch.randn(3, 6, 8, generator=torch.Generator().manual_seed(0))
    index = above_table_index(desc, rec)
    assert index.tree is None
    query = desc[:, 4, 5].clone()
    assert match_one("m", query, rec, desc, (0, 0), 0.25, index=index).uv == (5, 4)


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    ds = make_dataset(tmp_path_factory.mktemp("ds"), n_scenes=2, n_frames=4, mesh=False)
    with served(ds) as app:
        yield app


@pytest.mark.browser
def test_search_above_the_table_keeps_every_match_on_the_objects(app, browser):
    with match_page(app, browser) as (page, session):
        match = session.match
        match.above_table_checkbox.value = True
        wait_text(page, "Search above the table")
        deadline = time.monotonic() + 120  # the indices are built at selection, not on click
        while not all(app.ctx.descriptors.peek_above_table_index(k, m.name) is not None
                      for k in match.targets for m in app.ctx.models):
            assert time.monotonic() < deadline, "the above-table indices were never built"
            time.sleep(0.1)
        regions = {}
        for key in match.targets:
            rec = app.ctx.frames.get(key)
            regions[key] = foreground_mask(rec.depth, rec.K)
        on_table = 0
        for pixel in [(20, 20), (80, 60), (150, 110), (5, 115)]:
            for res in match.click(pixel):
                key = next(k for k in match.targets if app.ctx.frames.get(k).label == res.target)
                assert regions[key][res.uv[1], res.uv[0]], (pixel, res)
        match.above_table_checkbox.value = False
        for pixel in [(20, 20), (5, 115)]:  # the plain search does land off the objects
            for res in match.click(pixel):
                key = next(k for k in match.targets if app.ctx.frames.get(k).label == res.target)
                on_table += not regions[key][res.uv[1], res.uv[0]]
        assert on_table > 0
