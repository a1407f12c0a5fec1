"""The one training loop every variant runs through.

Per step: the variant samples a :class:`Batch`; the network describes all its
images in one pass; the loss terms are summed; Adam steps; the learning rate
decays on schedule. Checkpoints are written every ``checkpoint_every`` steps
(atomically; the JSON last), and a run started again with the same ``out``
resumes from its newest checkpoint, drawing the same samples it would have
drawn had it never stopped.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from cadon_viz.data import Dataset
from cadon_viz.model.checkpoint import (
    CheckpointError,
    latest_checkpoint,
    load_checkpoint,
    prune_checkpoints,
    save_checkpoint,
    step_stem,
)
from cadon_viz.model.loss import total_loss
from cadon_viz.model.network import DenseObjectNet
from cadon_viz.train import distributed
from cadon_viz.train.config import DEFAULT_CONFIG, TrainConfig, resume_conflicts
from cadon_viz.train.logging import TrainLogger
from cadon_viz.train.variants import Batch, VariantContext, make_variant, step_random

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainResult:
    """What a run ended with.

    Attributes:
        model_path: JSON record of the final model (``RUN/model.json``).
        start_step: Step the run started (or resumed) at.
        final_step: Step it ended at (``config.iterations``).
        first_loss: Mean loss over the first logged window of this process.
        final_loss: Mean loss over the last logged window.
        weights_checksum: Sum of this process's final weights (equal on every DDP rank).
    """

    model_path: Path
    start_step: int
    final_step: int
    first_loss: float
    final_loss: float
    weights_checksum: float = 0.0


def make_optimizer(network: torch.nn.Module, config: TrainConfig):
    """Adam with weight decay and a step decay of the learning rate.

    The fused Adam kernel is used where torch has one for the parameters' device
    (CPU and CUDA): on a CPU it is about 5x faster than the per-tensor loop.
    """
    kwargs: dict[str, Any] = {"lr": config.lr, "weight_decay": config.weight_decay}
    try:
        optimizer = torch.optim.Adam(network.parameters(), fused=True, **kwargs)
    except (RuntimeError, ValueError):  # a device without a fused kernel
        optimizer = torch.optim.Adam(network.parameters(), foreach=True, **kwargs)
    schedule = torch.optim.lr_scheduler.StepLR(
        optimizer, step_size=config.lr_decay_every, gamma=config.lr_decay
    )
    return optimizer, schedule


def train_step(model, optimizer, batch: Batch, margin: float):
    """One optimizer step; returns ``(loss, parts, descriptors)`` (detached parts)."""
    if batch.groups is None:
        descriptors = model(batch.images)
    else:  # one forward pass per group: BatchNorm statistics per group
        descriptors = torch.cat([model(x) for x in batch.images.split(list(batch.groups))])
    loss, parts = total_loss(descriptors, batch.terms, margin)
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    optimizer.step()
    return loss.detach(), parts, descriptors


def _meta(config: TrainConfig, variant: str, dataset: Path, step: int, **extra) -> dict:
    return {
        "step": step,
        "variant": variant,
        "data": str(dataset),
        "network": dataclasses.asdict(config.network) | {"weights_path": None},
        "train": config.to_dict(),
        **extra,
    }


def _resume(run_dir: Path, network, optimizer, schedule, config: TrainConfig) -> int:
    stem = latest_checkpoint(run_dir)
    if stem is None:
        return 0
    weights, meta, opt_state = load_checkpoint(stem, with_optimizer=True)
    saved = meta.get("network", {})
    for key in ("backbone", "descriptor_dim"):
        if saved.get(key) != getattr(config.network, key):
            raise CheckpointError(
                f"{stem}.json: run was started with {key}={saved.get(key)!r}, not "
                f"{getattr(config.network, key)!r}; choose another --out to start afresh"
            )
    changed = resume_conflicts(meta.get("train", {}), config.to_dict())
    if changed:
        raise CheckpointError(
            f"{stem}.json: the run was started with other training settings "
            f"({'; '.join(changed)}); give the same ones to resume, or another --out to "
            f"start afresh")
    network.load_state_dict(weights)
    optimizer.load_state_dict(opt_state)
    schedule.load_state_dict(meta["scheduler"])
    log.info("resumed from %s (step %d)", stem, meta["step"])
    return int(meta["step"])


def run_training(
    dataset: Path,
    out: Path,
    variant: str = "don",
    config: TrainConfig = DEFAULT_CONFIG,
    rerun: Path | None = None,
    rerun_live: bool = False,
    progress: bool = True,
) -> TrainResult:
    """Trains (or resumes training) a descriptor network.

    Args:
        dataset: Dataset folder in the Dense Object Nets layout.
        out: Run folder: checkpoints and the final ``model.safetensors`` / ``model.json``.
        variant: Registered training variant (``don``, ...).
        config: Training configuration.
        rerun: ``.rrd`` file to log to.
        rerun_live: Log to a live Rerun viewer.
        progress: Show a progress bar (main process only).
    """
    from tqdm import tqdm

    info = distributed.setup(config.device)
    out = Path(out)
    try:
        ds = Dataset.open(dataset)
        torch.manual_seed(config.seed)  # identical initialisation on every rank
        network = DenseObjectNet(config.network).to(info.device)
        optimizer, schedule = make_optimizer(network, config)
        start = _resume(out, network, optimizer, schedule, config)
        distributed.barrier(info)  # nobody writes before everyone has read
        model = distributed.wrap(network, info)
        out.mkdir(parents=True, exist_ok=True)
        sampler = make_variant(variant, VariantContext(ds, config, info.device, info.rank,
                                                       info.world_size, out))
        logger = TrainLogger(rerun, rerun_live) if info.is_main else TrainLogger()
        logger.graph(getattr(sampler, "graph", None))
        bar = tqdm(total=config.iterations, initial=start, desc=f"train {variant}",
                   disable=not (progress and info.is_main), dynamic_ncols=True)
        window: list[torch.Tensor] = []
        first_loss = final_loss = math.nan
        model.train()
        for step in range(start, config.iterations):
            batch = sampler.sample(step, step_random(config.seed, step, info.rank, info.device))
            loss, parts, descriptors = train_step(model, optimizer, batch, config.margin)
            schedule.step()
            window.append(loss)
            done = step + 1
            if done % config.log_every == 0 or done == config.iterations:
                mean = float(torch.stack(window).mean())
                first_loss = mean if math.isnan(first_loss) else first_loss
                final_loss, window = mean, []
                values = {"total": mean} | {k: float(v) for k, v in parts.items()}
                values["lr"] = schedule.get_last_lr()[0]
                logger.scalars(done, values)
                bar.set_postfix(loss=f"{mean:.4f}", matches=batch.info.get("num_matches", 0))
            if done % config.image_log_every == 0 or done == 1:
                logger.images(done, batch.images, descriptors, batch.terms[0])
            bar.update(1)
            if info.is_main and (done % config.checkpoint_every == 0
                                 or done == config.iterations):
                save_checkpoint(
                    step_stem(out, done), network.state_dict(),
                    _meta(config, variant, dataset, done, scheduler=schedule.state_dict(),
                          metrics={"loss": final_loss}),
                    optimizer.state_dict(),
                )
                prune_checkpoints(out, config.keep_checkpoints)
        bar.close()
        final = max(start, config.iterations)
        model_json = out / "model.json"
        if info.is_main:
            save_checkpoint(
                out / "model", network.state_dict(),
                _meta(config, variant, dataset, final, metrics={"loss": final_loss}),
            )
        logger.close()
        distributed.barrier(info)
        checksum = sum(float(p.detach().double().sum()) for p in network.parameters())
        return TrainResult(model_json, start, final, first_loss, final_loss, checksum)
    finally:
        distributed.teardown(info)
