"""Shipping a trained run: fp16 weights and a model card, small enough for ``checkpoints/``.

A shipped checkpoint is an ordinary checkpoint (``name.safetensors`` + ``name.json``), loadable
by :meth:`cadon_viz.model.infer.DescriptorModel.load`; its JSON is the model card: data,
variant, iterations, resolution, the full training configuration, and benchmark metrics with
the command that measured them.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from cadon_viz.errors import OptionError, UserError
from cadon_viz.model.checkpoint import (
    load_checkpoint,
    resolve_model_path,
    save_checkpoint,
    stem_of,
)


def refuse_same_stem(run: Path, out: Path) -> None:
    """Raises :class:`OptionError` when ``out`` would overwrite the checkpoint ``run``
    resolves to (shipping rewrites the card: in place, what it held would be lost)."""
    source = resolve_model_path(Path(run))
    if stem_of(Path(out)).resolve() == source.resolve():
        raise OptionError("--out", f"{out} is the checkpoint being shipped ({source}); "
                                   f"choose another output stem")


def figures_of(metrics: Path, name: str) -> tuple[dict[str, Any], str | None]:
    """One model's figures in a ``cadon-viz eval correspondence`` metrics.json (with their
    intervals, and under ``paired`` its differences to the reference on the same pairs), and
    the command recorded beside it (``command.txt``), if any.

    Raises:
        UserError: naming the file when it is missing, not JSON of the expected shape, or
            holds no figures for ``name``.
    """
    where = f"--metrics {metrics}"
    try:
        data = json.loads(Path(metrics).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UserError(f"{where}: file is missing") from None
    except json.JSONDecodeError as e:
        raise UserError(f"{where}: not valid JSON (line {e.lineno}, column {e.colno}): "
                        f"{e.msg}") from None
    except (UnicodeDecodeError, IsADirectoryError):
        raise UserError(f"{where}: not a metrics.json text file") from None
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise UserError(f"{where}: expected {{target kind: {{model: figures}}}} as written "
                        f"by `cadon-viz eval correspondence`")
    figures = {kind: per[name] for kind, per in data.items() if name in per}
    paired = {kind: {label: d for label, d in table.items() if label.startswith(f"{name} - ")}
              for kind, table in data.get("paired", {}).items() if isinstance(table, dict)}
    if any(paired.values()):
        figures["paired"] = {kind: rows for kind, rows in paired.items() if rows}
    if not figures:
        raise UserError(f"{where}: no figures for model {name!r} (has "
                        f"{sorted({k for per in data.values() for k in per})})")
    recorded = Path(metrics).parent / "command.txt"
    return figures, (recorded.read_text().strip() if recorded.is_file() else None)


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

    A checkpoint that was shipped before keeps its card's metrics (with their command),
    notes and resolution where no new ones are given.

    Raises:
        OptionError: when ``out`` is the checkpoint ``run`` itself.
    """
    refuse_same_stem(run, out)
    weights, meta, _ = load_checkpoint(resolve_model_path(Path(run)))
    half = {k: v.half() if v.is_floating_point() else v for k, v in weights.items()}
    train = meta.get("train", {})
    prior = meta.get("card") if isinstance(meta.get("card"), dict) else {}
    if not metrics:
        metrics, metrics_command = prior.get("metrics"), prior.get("metrics_command")
    sizes = list(resolution) if resolution else [train.get("width"), train.get("height")]
    if None in sizes and prior.get("resolution"):
        sizes = list(prior["resolution"])
    card = {k: v for k, v in meta.items() if k not in ("format", "version", "optimizer")}
    card["card"] = {
        "variant": meta.get("variant"),
        "data": meta.get("data"),
        "iterations": meta.get("step"),
        "resolution": sizes,
        "backbone": meta.get("network", {}).get("backbone"),
        "descriptor_dim": meta.get("network", {}).get("descriptor_dim"),
        "dtype": "float16",
        "metrics": metrics or {},
        "metrics_command": metrics_command,
        "notes": notes if notes is not None else prior.get("notes"),
    }
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    return save_checkpoint(out, half, card)
