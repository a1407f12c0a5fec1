"""The browser app, in real chromium, serves a dataset imported from BOP (the hand-written
fixture): the page lists its scenes and switches between them."""

from __future__ import annotations

import pytest
from test_bop_support import write_bop_fixture

from cadon_viz.bop.importer import ImportOptions, import_bop
from cadon_viz.data import Dataset
from cadon_viz.testing import open_page, served, wait_text

pytestmark = [pytest.mark.browser]


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    root = tmp_path_factory.mktemp("bop") / "fixture"
    write_bop_fixture(root)
    out = tmp_path_factory.mktemp("imported") / "ds"
    import_bop(root, out, ImportOptions(progress=False))
    with served(Dataset.open(out)) as app:
        yield app


def test_the_app_serves_an_imported_bop_dataset(app, browser):
    page, session = open_page(app, browser)
    try:
        wait_text(page, "test_000001 / 000000")  # the first scene's first frame, shown
        session.scenes.select_scene("test_000002")
        wait_text(page, "No mesh for test_000002")  # real data: no TSDF until reconstruct
        session.scenes.select_frame(1)
        wait_text(page, "test_000002 / 000005")  # the BOP image id is the frame index
        assert session.scenes.scene_name == "test_000002"
    finally:
        page.close()
