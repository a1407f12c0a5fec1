"""``cadon-viz demo``: the embedded default behind README's first command.

Generates the ``demo`` dataset if it is missing (deterministic; resumes a
partial one), reconstructs its TSDF meshes, checks it, and serves the browser
app with the checkpoints shipped in ``checkpoints/``.
"""

from __future__ import annotations

import math
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# The clutter frames' scale the demo serves by default: its objects look about half as large in
# clutter as in the captures, and the shipped DON+Soft's clicks gain from 2 (docs/quickstart.md)
DEMO_CLUTTER_SCALE = 2.0


def shipped_checkpoints(folder: Path) -> list[Path]:
    """The model checkpoints (``*.safetensors`` with a ``.json`` card) in ``folder``, sorted."""
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.glob("*.safetensors") if p.with_suffix(".json").is_file())


def prepare_demo(data: Path, preset: str = "demo", seed: int = 0, progress: bool = True) -> int:
    """Generates (if needed), reconstructs and checks the demo dataset; returns problem count."""
    from cadon_viz.data import Dataset
    from cadon_viz.data.check import check_dataset
    from cadon_viz.recon.tsdf import reconstruct_scene
    from cadon_viz.sim.presets import generate_dataset

    summary = generate_dataset(data, preset=preset, seed=seed, progress=progress)
    print(f"dataset {data}: {summary['scenes']} scenes ({summary['skipped']} already complete)")
    dataset = Dataset.open(data)
    todo = [s for s in dataset if s.mesh_path is None]
    if todo:
        from tqdm import tqdm

        for scene in tqdm(todo, desc="reconstruct", unit="scene", disable=not progress):
            reconstruct_scene(scene)
    problems = check_dataset(data, progress=False)
    for p in problems:
        print(f"ERROR {p}")
    print(f"check: {len(problems)} problem(s)" if problems else "check: OK")
    return len(problems)


def demo(
    data: Path = Path("data/demo"),
    checkpoints: Path = REPO / "checkpoints",
    host: str = "127.0.0.1",
    port: int = 8080,
    seed: int = 0,
    preset: str = "demo",
    serve: bool = True,
    clutter_scale: float = DEMO_CLUTTER_SCALE,
) -> int:
    """Runs the embedded default: demo data (generated once), TSDF meshes, shipped models, app.

    Args:
        data: Where the demo dataset lives (generated there if missing).
        checkpoints: Folder of shipped checkpoints (DON, DON+Soft) to load.
        host: Interface the app binds (localhost by default).
        port: TCP port of the app.
        seed: Seed of the demo dataset.
        preset: Dataset preset (demo; tiny for a quick look).
        serve: Start the browser app after preparing the data (--no-serve: prepare only).
        clutter_scale: Describe the clutter scenes' frames at this multiple of each model's
            training size (``cadon-viz serve --clutter-scale``): the objects there look
            about half as large as in the captures. 2 by default: the shipped DON+Soft's
            clicks land on the clicked category more often so (docs/quickstart.md); 1
            describes them as trained.

    Raises:
        OptionError: naming ``--clutter-scale`` when it is not a positive number, before
            anything is generated.
    """
    from cadon_viz.errors import OptionError

    if not (math.isfinite(clutter_scale) and clutter_scale > 0):
        raise OptionError("--clutter-scale", f"must be a positive number, got {clutter_scale}")
    if prepare_demo(data, preset, seed):
        return 1
    models = shipped_checkpoints(checkpoints)
    print(f"models: {', '.join(p.stem for p in models) or 'none shipped'}")
    if not serve:
        return 0
    from cadon_viz.viz.commands import AppSetupError

    try:
        app = start_app(data, checkpoints, host, port, clutter_scale)
    except AppSetupError as e:
        print(f"ERROR {e}")
        return 1
    print(f"cadon-viz demo: open {app.url} in a browser (Ctrl+C stops)")
    app.wait()
    return 0


def start_app(data: Path, checkpoints: Path, host: str = "127.0.0.1", port: int = 8080,
              clutter_scale: float = DEMO_CLUTTER_SCALE):
    """The app over a prepared demo dataset with the shipped checkpoints (and their graph),
    the clutter frames described at ``clutter_scale`` times the training size."""
    from cadon_viz.viz.commands import build_app

    graph = checkpoints / "graph_demo.npz"
    return build_app(data, shipped_checkpoints(checkpoints), host, port,
                     graph=graph if graph.is_file() else None, clutter_scale=clutter_scale)
