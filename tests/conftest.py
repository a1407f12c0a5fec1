import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def tiny_sim(tmp_path_factory):
    """The `tiny` simulated preset (a few seconds), generated once per test session."""
    from cadon_viz.sim.presets import generate_dataset

    root = tmp_path_factory.mktemp("tiny_sim") / "tiny"
    generate_dataset(root, preset="tiny", seed=0, progress=False)
    return root


@pytest.fixture(scope="module")
def browser():
    """Headless Debian chromium (``cadon_viz.testing.launch_chromium``), one per test module."""
    from playwright.sync_api import sync_playwright

    from cadon_viz.testing import launch_chromium

    with sync_playwright() as p:
        b = launch_chromium(p)
        yield b
        b.close()
