"""Starting a training run from a trained model's weights (``--init-from``).

A run that starts from another run's weights (say, a network trained at 160x120 and then
trained on at 320x240, or a shipped model trained on on one's own objects) loads only the
network's weights: the optimizer, the learning-rate schedule and the step count start afresh.
The network the new run asks for must be the one the weights were trained as (backbone,
descriptor dimensions, normalisation, decoder); the input size may differ, since the network
is fully convolutional.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from cadon_viz.model.checkpoint import (
    CheckpointError,
    load_checkpoint,
    resolve_model_path,
    shape_mismatch,
)

SHAPE_FIELDS = ("backbone", "descriptor_dim", "norm", "decoder")
"""The network settings a run started from other weights must share with them."""


def network_differences(saved: dict[str, Any], wanted: dict[str, Any]) -> list[str]:
    """``"field: saved -> wanted"`` for each of :data:`SHAPE_FIELDS` the two records differ in
    (a field an older record lacks is not compared)."""
    return [f"{key}: {saved[key]!r} -> {wanted.get(key)!r}" for key in SHAPE_FIELDS
            if key in saved and saved[key] != wanted.get(key)]


def load_initial_weights(path: Path, network: torch.nn.Module,
                         wanted: dict[str, Any]) -> dict[str, Any]:
    """Loads the weights of the model at ``path`` into ``network``, in place.

    Args:
        path: A model or checkpoint file, its stem, or a run folder (its final model, else
            its latest checkpoint).
        network: The freshly built network of the new run.
        wanted: The new run's network settings (``dataclasses.asdict`` of its config).

    Returns:
        What the new run records of its start: the file, its step, its variant, the
        training size and the wall seconds its own training took (None where unrecorded).

    Raises:
        CheckpointError: naming the file when it is missing or unreadable, when it was
            trained as another network, or when its weights are not finite (the reader's
            check).
    """
    stem = resolve_model_path(Path(path))
    weights, meta, _ = load_checkpoint(stem)
    differences = network_differences(meta.get("network") or {}, wanted)
    if differences:
        raise CheckpointError(
            f"{stem}.json: --init-from needs the network the weights were trained as "
            f"({'; '.join(differences)}); give the same --network options")
    problems = shape_mismatch(weights, network.state_dict())
    if problems:
        raise CheckpointError(f"{stem}.safetensors: weights do not fit the network: "
                              + "; ".join(problems[:3]))
    network.load_state_dict(weights)
    train = meta.get("train") or {}
    return {
        "path": str(stem),
        "step": meta.get("step"),
        "variant": meta.get("variant"),
        "height": train.get("height"),
        "width": train.get("width"),
        "train_seconds": (meta.get("metrics") or {}).get("train_seconds"),
    }
