"""``cadon-viz serve``."""

from __future__ import annotations

import math
from pathlib import Path

import tyro

from cadon_viz.errors import UserError


def serve(
    dataset: tyro.conf.Positional[Path],
    models: list[Path] = [],  # noqa: B006 - tyro reads the default; it is never mutated
    host: str = "127.0.0.1",
    port: int = 8080,
    rerun: Path | None = None,
    graph: Path | None = None,
    standins: bool = False,
    device: str | None = None,
    threads: int = 1,
    allow_origin: list[str] = [],  # noqa: B006 - tyro reads the default; it is never mutated
    clutter_scale: float = 1.0,
) -> int:
    """Serves the browser app over a dataset and trained runs (localhost by default).

    Panels: Scenes (TSDF mesh, camera frustums, a frame's point cloud and mask),
    Match (click a source pixel, see every model's best match in every target),
    TSNE (each model's descriptors) and Graph (the similarity graph).

    Args:
        dataset: Dataset folder in the Dense Object Nets layout.
        models: Run folders or checkpoints to compare (e.g. DON and DON+Soft).
        host: Interface to bind; give 0.0.0.0 only to serve other machines.
        port: TCP port.
        rerun: Also write what the app shows to this Rerun .rrd file.
        graph: Similarity graph .npz (default: graph.npz inside a run folder, if any).
        standins: Add the analytic known-answer models (pixel position, colour).
        device: Torch device for the models (default: cuda when available).
        threads: Torch CPU threads. One keeps a click's maths fast on a busy machine
            (multi-threaded small ops stall when cores are shared); describing newly
            selected images on the CPU is then slower.
        allow_origin: Further origins (scheme://host:port) whose pages may connect, e.g.
            http://myhost:8080 when the app is opened by another name than --host; pages
            of any other site are refused.
        clutter_scale: Describe the clutter (multi-object) scenes' frames at this multiple
            of each model's training size: objects in clutter look about half as large as
            in the single-object captures, and 2 shows them to the network at the size it
            learned them (docs/results/clutter.md, *Object scale*).
    """
    try:
        app = build_app(dataset, list(models), host, port, rerun, graph, standins, device,
                        threads, list(allow_origin), clutter_scale)
    except AppSetupError as e:
        print(f"ERROR {e}")
        return 1
    print(f"cadon-viz serving {app.ctx.dataset.root} at {app.url} (Ctrl+C stops)")
    app.wait()
    return 0


class AppSetupError(UserError):
    """The app cannot start: a bad dataset or a model that does not load."""


def build_app(
    dataset: Path,
    models: list[Path],
    host: str = "127.0.0.1",
    port: int = 8080,
    rerun: Path | None = None,
    graph: Path | None = None,
    standins: bool = False,
    device: str | None = None,
    threads: int = 1,
    allow_origin: list[str] | None = None,
    clutter_scale: float = 1.0,
):
    """Starts the app (serving in the background) and returns it; see :func:`serve`.

    Raises:
        AppSetupError: naming the dataset or model at fault.
        OptionError: naming ``--host`` or ``--port`` when the app cannot listen there,
            or ``--allow-origin`` when one is not an origin.
    """
    import torch

    from cadon_viz.data import Dataset, DatasetError
    from cadon_viz.errors import OptionError
    from cadon_viz.model.checkpoint import CheckpointError
    from cadon_viz.viz.address_check import check_listen
    from cadon_viz.viz.app import App, find_graph
    from cadon_viz.viz.context import AppContext
    from cadon_viz.viz.models import load_models, standin_models
    from cadon_viz.web_origin import check_allow_origins

    if not (math.isfinite(clutter_scale) and clutter_scale > 0):
        raise OptionError("--clutter-scale", f"must be a positive number, got {clutter_scale}")
    check_listen(host, port)  # before minutes of loading, and viser would move port
    check_allow_origins(allow_origin or ())
    if threads > 0:
        torch.set_num_threads(threads)
    try:
        ds = Dataset.open(dataset)
    except DatasetError as e:
        raise AppSetupError(str(e)) from None
    try:
        loaded = load_models(list(models), device=device, clutter_scale=clutter_scale)
    except CheckpointError as e:
        raise AppSetupError(str(e)) from None
    except (OSError, ValueError, KeyError) as e:
        raise AppSetupError(f"could not load a model: {e}") from None
    if standins or not loaded:
        if not loaded:
            print("no --models given: showing the analytic stand-in models")
        loaded += standin_models()
    graph_obj = None
    graph_path = graph or find_graph(list(models))
    if graph_path is not None:
        from cadon_viz.graph.store import SimilarityGraph

        try:
            graph_obj = SimilarityGraph.load(graph_path)
        except Exception as e:  # noqa: BLE001 - a bad graph should not stop the other panels
            print(f"WARNING graph not shown: {e}")
    log = None
    if rerun is not None:
        from cadon_viz.viz.rerun_export import RerunLog

        log = RerunLog(rerun)
    app = App(AppContext.create(ds, loaded, graph_obj, log), host=host, port=port,
              allow_origins=allow_origin or ())
    if app.port != port:  # taken between the check and viser's bind: viser moved on
        app.stop()
        raise OptionError("--port", f"{port} was taken while the app started (pass another "
                                    f"--port)")
    return app
