"""``cadon-viz ship``: a trained run as a small checkpoint with its model card."""

from __future__ import annotations

from pathlib import Path

import tyro


def ship(
    run: tyro.conf.Positional[Path],
    out: Path,
    metrics: Path | None = None,
    notes: str | None = None,
) -> int:
    """Writes a run as a small fp16 checkpoint with a model card (for checkpoints/).

    Args:
        run: Trained run folder (or checkpoint).
        out: Output stem, e.g. checkpoints/don_demo (writes .safetensors and .json).
        metrics: metrics.json of `cadon-viz eval correspondence` that evaluated this run; its
            figures for this model and the command beside it go into the card.
        notes: Free text for the card.
    """
    from cadon_viz.data import Dataset, DatasetError
    from cadon_viz.errors import writable_dir
    from cadon_viz.model.checkpoint import model_name, read_meta, resolve_model_path
    from cadon_viz.model.ship import figures_of, refuse_same_stem
    from cadon_viz.model.ship import ship as ship_run

    # a UserError below is one ERROR line naming the file or option (cadon_viz.cli)
    meta = read_meta(resolve_model_path(run))
    refuse_same_stem(run, out)
    writable_dir(out.parent, "--out")
    figures, command = {}, None
    if metrics is not None:
        figures, command = figures_of(metrics, model_name(run, meta))
    resolution = None
    try:
        _, width, height = Dataset.open(meta["data"]).scenes[0].camera
        train = meta.get("train", {})
        resolution = (train.get("width") or width, train.get("height") or height)
    except (DatasetError, KeyError, OSError):
        pass
    path = ship_run(run, out, figures, command, notes, resolution)
    size = sum(p.stat().st_size for p in path.parent.glob(path.stem + ".*"))
    print(f"wrote {path} ({size / 1e6:.1f} MB with weights)")
    return 0
