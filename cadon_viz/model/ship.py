"""Shipping a trained run: fp16 weights and a model card, small enough for ``checkpoints/``.

A shipped checkpoint is an ordinary checkpoint (``name.safetensors`` + ``name.json``), loadable
by :meth:`cadon_viz.model.infer.DescriptorModel.load`; its JSON is the model card: data,
variant, iterations, resolution, the full training configuration, and benchmark metrics with
the command that measured them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cadon_viz.model.checkpoint import load_checkpoint, resolve_model_path, save_checkpoint


def ship(
    run: Path,
    out: Path,
    metrics: dict[str, Any] | None = None,
    metrics_command: str | None = None,
    notes: str | None = None,
    resolution: tuple[int, int] | None = None,
) -> Path:
    """Writes ``out.safetensors`` (fp16) and the model card ``out.json``.

    Args:
        run: A run folder or checkpoint.
        out: Output stem, e.g. ``checkpoints/don_demo``.
        metrics: Benchmark figures to record (e.g. from ``cadon-viz eval correspondence``).
        metrics_command: The exact command that measured them.
        notes: Free text (how it was trained, what it is for).
        resolution: ``(width, height)`` it was trained at, when the run used the data's own.
    """
    weights, meta, _ = load_checkpoint(resolve_model_path(Path(run)))
    half = {k: v.half() if v.is_floating_point() else v for k, v in weights.items()}
    train = meta.get("train", {})
    card = {k: v for k, v in meta.items() if k not in ("format", "version", "optimizer")}
    card["card"] = {
        "variant": meta.get("variant"),
        "data": meta.get("data"),
        "iterations": meta.get("step"),
        "resolution": list(resolution) if resolution else [train.get("width"),
                                                             train.get("height")],
        "backbone": meta.get("network", {}).get("backbone"),
        "descriptor_dim": meta.get("network", {}).get("descriptor_dim"),
        "dtype": "float16",
        "metrics": metrics or {},
        "metrics_command": metrics_command,
        "notes": notes,
    }
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    return save_checkpoint(out, half, card)
