import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import pytest  # noqa: E402


@pytest.fixture(scope="session", autouse=True)
def temporary_files_in_basetemp(tmp_path_factory):
    """Points ``tempfile`` and every subprocess (``TMPDIR``) at a folder of pytest's own.

    Tests kill `generate`, `train` and the servers on purpose, and a killed process leaves
    its temporary folder behind; here it lands in pytest's folder, which pytest removes when
    the run passes (``tmp_path_retention_policy = "failed"`` in pyproject.toml), not in /tmp.
    """
    folder = tmp_path_factory.mktemp("tmp")
    patch = pytest.MonkeyPatch()
    patch.setenv("TMPDIR", str(folder))
    patch.setattr(tempfile, "tempdir", str(folder))
    yield folder
    patch.undo()


@pytest.fixture(scope="session")
def tiny_sim(tmp_path_factory):
    """The `tiny` simulated preset (a few seconds), generated once per test session."""
    from cadon_viz.sim.presets import generate_dataset

    root = tmp_path_factory.mktemp("tiny_sim") / "tiny"
    generate_dataset(root, preset="tiny", seed=0, progress=False)
    return root


@pytest.fixture(scope="session")
def tiny_don(tiny_sim, tmp_path_factory):
    """A DON trained for one step on ``tiny_sim`` (ResNet-18 from random weights), once per
    test session: its run folder, named ``don`` (so its method name is ``don``); read only."""
    from cadon_viz.model.network import NetworkConfig
    from cadon_viz.train.config import TrainConfig
    from cadon_viz.train.loop import run_training

    run = tmp_path_factory.mktemp("tiny_don") / "don"
    run_training(tiny_sim, run, "don", TrainConfig(
        iterations=1, network=NetworkConfig(backbone="resnet18", imagenet=False)),
        progress=False)
    return run


@pytest.fixture(scope="module")
def browser():
    """Headless Debian chromium (``cadon_viz.testing.launch_chromium``), one per test module."""
    from playwright.sync_api import sync_playwright

    from cadon_viz.testing import launch_chromium

    with sync_playwright() as p:
        b = launch_chromium(p)
        yield b
        b.close()
