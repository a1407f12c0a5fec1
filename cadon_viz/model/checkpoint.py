"""Checkpoints: ``name.safetensors`` (weights) + ``name.json`` (config, step,
metrics) + optionally ``name.optim.safetensors`` (optimizer state). No pickle.

Every file is written to a temporary file and renamed into place; the JSON is
written last and is the commit record, so a checkpoint whose JSON exists is
complete. A training run keeps its checkpoints as ``RUN/checkpoints/step_NNNNNN.*``
and its final model as ``RUN/model.*``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load as st_load
from safetensors.torch import save as st_save

from cadon_viz.data.files import atomic_write_bytes, atomic_write_text
from cadon_viz.errors import UserError

FORMAT = "cadon-viz-checkpoint"
VERSION = 1
_STEP_RE = re.compile(r"^step_(\d+)\.json$")


class CheckpointError(UserError):
    """A checkpoint file is missing, unreadable or inconsistent; the message names it."""


def stem_of(path: Path) -> Path:
    """``dir/name`` for ``dir/name.json``, ``dir/name.safetensors`` or ``dir/name``."""
    path = Path(path)
    for suffix in (".optim.safetensors", ".safetensors", ".json"):
        if path.name.endswith(suffix):
            return path.with_name(path.name[: -len(suffix)])
    return path


def model_name(path: Path, meta: dict) -> str:
    """The method name a model gets in the evaluation tables: its variant and file stem."""
    variant = meta.get("variant")
    stem = path.name if path.is_dir() else path.stem
    return f"{variant}:{stem}" if variant and variant not in stem else stem


def _tensors_bytes(tensors: dict[str, torch.Tensor], step: int) -> bytes:
    clean = {k: v.detach().to("cpu").contiguous() for k, v in tensors.items()}
    return st_save(clean, metadata={"format": FORMAT, "step": str(step)})


def _read_tensors(path: Path) -> dict[str, torch.Tensor]:
    if not path.is_file():
        raise CheckpointError(f"{path}: checkpoint file is missing")
    try:
        tensors = st_load(path.read_bytes())
    except Exception as e:  # noqa: BLE001 - any decoding failure means a bad file
        raise CheckpointError(f"{path}: not a readable safetensors file ({e})") from None
    bad = non_finite(tensors)
    if bad:
        name, count, total = bad
        raise CheckpointError(f"{path}: tensor {name!r} holds NaN or inf ({count} of {total} "
                              f"values); the weights are unusable")
    return tensors


def non_finite(tensors: dict[str, torch.Tensor]) -> tuple[str, int, int] | None:
    """The first floating-point tensor holding NaN or inf, as ``(name, how many, of how
    many values)``; None when every value is finite."""
    for name, value in tensors.items():
        if value.is_floating_point():
            finite = torch.isfinite(value)
            if not bool(finite.all()):
                return name, int((~finite).sum()), value.numel()
    return None


def shape_mismatch(found: dict[str, torch.Tensor], wanted: dict[str, torch.Tensor]
                   ) -> list[str]:
    """What keeps ``found`` weights from loading into a network whose state is ``wanted``:
    one phrase per missing, unexpected or wrongly shaped tensor (empty when they fit)."""
    problems = [
        f"tensor {k!r} has shape {tuple(v.shape)}, the network's is {tuple(wanted[k].shape)}"
        for k, v in found.items() if k in wanted and v.shape != wanted[k].shape
    ]
    problems += [f"tensor {k!r} is missing" for k in wanted if k not in found]
    problems += [f"tensor {k!r} is not part of the network" for k in found if k not in wanted]
    return problems


# --------------------------------------------------------------------------- optimizer state


def optimizer_to_tensors(state: dict[str, Any]) -> tuple[dict[str, torch.Tensor], dict]:
    """Splits ``optimizer.state_dict()`` into tensors and a JSON-able rest."""
    tensors: dict[str, torch.Tensor] = {}
    scalars: dict[str, dict[str, Any]] = {}
    for pid, entries in state["state"].items():
        for name, value in entries.items():
            if isinstance(value, torch.Tensor):
                tensors[f"state.{pid}.{name}"] = value
            else:
                scalars.setdefault(str(pid), {})[name] = value
    return tensors, {"param_groups": state["param_groups"], "scalars": scalars}


def optimizer_from_tensors(tensors: dict[str, torch.Tensor], rest: dict) -> dict[str, Any]:
    """Inverse of :func:`optimizer_to_tensors`."""
    state: dict[int, dict[str, Any]] = {}
    for key, value in tensors.items():
        _, pid, name = key.split(".", 2)
        state.setdefault(int(pid), {})[name] = value
    for pid, entries in rest.get("scalars", {}).items():
        state.setdefault(int(pid), {}).update(entries)
    groups = []
    for group in rest["param_groups"]:
        group = dict(group)
        if isinstance(group.get("betas"), list):
            group["betas"] = tuple(group["betas"])
        groups.append(group)
    return {"state": state, "param_groups": groups}


# --------------------------------------------------------------------------- save / load


def save_checkpoint(
    stem: Path,
    model_state: dict[str, torch.Tensor],
    meta: dict[str, Any],
    optimizer_state: dict[str, Any] | None = None,
) -> Path:
    """Writes ``stem.safetensors``, optionally ``stem.optim.safetensors``, then ``stem.json``.

    Args:
        stem: Path without suffix.
        model_state: Network ``state_dict()`` (a ``module.`` prefix from DDP is removed).
        meta: JSON-able description; must hold ``step``.
        optimizer_state: ``optimizer.state_dict()`` to store for resuming.

    Returns:
        The JSON path.
    """
    stem = stem_of(stem)
    step = int(meta["step"])
    weights = {k.removeprefix("module."): v for k, v in model_state.items()}
    record = {"format": FORMAT, "version": VERSION, **meta}
    if optimizer_state is not None:
        tensors, rest = optimizer_to_tensors(optimizer_state)
        atomic_write_bytes(stem.with_name(stem.name + ".optim.safetensors"),
                           _tensors_bytes(tensors, step))
        record["optimizer"] = rest
    atomic_write_bytes(stem.with_name(stem.name + ".safetensors"), _tensors_bytes(weights, step))
    json_path = stem.with_name(stem.name + ".json")
    atomic_write_text(json_path, json.dumps(record, indent=2, default=str) + "\n")
    return json_path


def read_meta(path: Path) -> dict[str, Any]:
    """The JSON record of a checkpoint (``path`` with or without suffix)."""
    json_path = stem_of(path).with_name(stem_of(path).name + ".json")
    if not json_path.is_file():
        raise CheckpointError(f"{json_path}: checkpoint record is missing")
    try:
        meta = json.loads(json_path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise CheckpointError(f"{json_path}: malformed checkpoint JSON ({e})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise CheckpointError(f"{json_path}: not a cadon-viz checkpoint record")
    return meta


def load_checkpoint(
    path: Path, with_optimizer: bool = False
) -> tuple[dict[str, torch.Tensor], dict[str, Any], dict[str, Any] | None]:
    """Reads a checkpoint.

    Returns:
        ``(model_state, meta, optimizer_state)``; the optimizer state is None
        unless asked for. Raises :class:`CheckpointError` on any inconsistency.
    """
    stem = stem_of(path)
    meta = read_meta(stem)
    weights_path = stem.with_name(stem.name + ".safetensors")
    weights = _read_tensors(weights_path)
    optimizer_state = None
    if with_optimizer:
        if "optimizer" not in meta:
            raise CheckpointError(f"{stem}.json: holds no optimizer state to resume from")
        optim_path = stem.with_name(stem.name + ".optim.safetensors")
        optimizer_state = optimizer_from_tensors(_read_tensors(optim_path), meta["optimizer"])
    return weights, meta, optimizer_state


def checkpoint_dir(run_dir: Path) -> Path:
    return Path(run_dir) / "checkpoints"


def step_stem(run_dir: Path, step: int) -> Path:
    return checkpoint_dir(run_dir) / f"step_{step:06d}"


def list_checkpoints(run_dir: Path) -> list[tuple[int, Path]]:
    """Committed checkpoints of a run as ``(step, stem)``, oldest first."""
    folder = checkpoint_dir(run_dir)
    if not folder.is_dir():
        return []
    found = []
    for p in folder.iterdir():
        m = _STEP_RE.match(p.name)
        if m:
            found.append((int(m.group(1)), p.with_name(p.name[: -len(".json")])))
    return sorted(found)


def latest_checkpoint(run_dir: Path) -> Path | None:
    """Stem of the newest committed checkpoint that reads back, or None."""
    for _, stem in reversed(list_checkpoints(run_dir)):
        try:
            read_meta(stem)
        except CheckpointError:
            continue
        if stem.with_name(stem.name + ".safetensors").is_file():
            return stem
    return None


def prune_checkpoints(run_dir: Path, keep: int) -> None:
    """Deletes all but the newest ``keep`` checkpoints (JSON first, so none is half-listed)."""
    for _, stem in list_checkpoints(run_dir)[:-keep] if keep > 0 else []:
        for suffix in (".json", ".safetensors", ".optim.safetensors"):
            stem.with_name(stem.name + suffix).unlink(missing_ok=True)


def resolve_model_path(path: Path) -> Path:
    """Stem of the model to load for ``path``: a checkpoint file or stem, or a run folder
    (its final ``model`` if training finished, else its latest checkpoint)."""
    path = Path(path)
    if path.is_dir():
        if (path / "model.json").is_file():
            return path / "model"
        latest = latest_checkpoint(path)
        if latest is None:
            raise CheckpointError(f"{path}: run folder holds no model.json and no checkpoint")
        return latest
    return stem_of(path)
