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
import hashlib
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from cadon_viz.data import Dataset, layout
from cadon_viz.errors import OptionError, UserError
from cadon_viz.model.checkpoint import (
    CheckpointError,
    checkpoint_dir,
    latest_checkpoint,
    load_checkpoint,
    non_finite,
    prune_checkpoints,
    save_checkpoint,
    step_stem,
)
from cadon_viz.model.loss import total_loss
from cadon_viz.model.network import DenseObjectNet
from cadon_viz.stale import remove_stale_temporaries
from cadon_viz.train import distributed
from cadon_viz.train.config import DEFAULT_CONFIG, TrainConfig, resume_conflicts
from cadon_viz.train.init_weights import load_initial_weights
from cadon_viz.train.logging import TrainLogger
from cadon_viz.train.variants import (
    Batch,
    VariantContext,
    make_variant,
    step_random,
    training_scenes,
)

log = logging.getLogger(__name__)

# a run whose first steps (this many, or all of a shorter run) found no match stops
ZERO_MATCH_STEPS = 20


class TrainingError(UserError):
    """Training cannot go on: its loss left the finite numbers, or its data gives no match."""


class _NonFiniteLoss(Exception):
    """Raised by :func:`train_step` before the backward pass of a NaN or infinite loss."""

    def __init__(self, value: float):
        self.value = value
        super().__init__(value)


def check_device(device: str | None) -> None:
    """Raises :class:`OptionError` for ``--device`` naming a device this machine lacks.

    Args:
        device: ``cpu``, ``cuda``, ``cuda:1``, ... (None: chosen automatically).
    """
    if device is None:
        return
    try:
        parsed = torch.device(device)
    except (RuntimeError, ValueError):
        raise OptionError("--device", f"{device!r} is not a torch device (cpu, cuda, cuda:1, "
                                      f"mps, ...)") from None
    if parsed.type == "cuda":
        count = torch.cuda.device_count() if torch.cuda.is_available() else 0
        if count == 0:
            raise OptionError("--device", f"{device}: this machine has no usable CUDA GPU "
                                          f"(use --device cpu, or leave it out)")
        if parsed.index is not None and parsed.index >= count:
            raise OptionError("--device", f"{device}: this machine has {count} CUDA GPU(s) "
                                          f"(cuda:0 to cuda:{count - 1})")
    elif parsed.type == "mps" and not torch.backends.mps.is_available():
        raise OptionError("--device", "mps: this machine has no usable MPS device")


def dataset_fingerprint(dataset: Dataset) -> str:
    """A short, stable description of the training data a run is trained on.

    Hashes, per training sequence (sorted by name), its name and the bytes of its
    ``pose_data.yaml``, ``camera_info.yaml`` and ``scene.yaml``: cheap (no image is read),
    the same for a copied or moved dataset, and different for other scenes, frames,
    poses or intrinsics.

    Returns:
        e.g. ``"3 sequences, 36 frames, sha256 1a2b3c4d5e6f"``.
    """
    digest = hashlib.sha256()
    scenes = sorted(training_scenes(dataset), key=lambda scene: scene.name)
    frames = 0
    for scene in scenes:
        digest.update(scene.name.encode("utf-8") + b"\0")
        for path in (layout.pose_data_path(scene.path), layout.camera_info_path(scene.path),
                     layout.scene_meta_path(scene.path)):
            data = path.read_bytes() if path.is_file() else b""
            digest.update(len(data).to_bytes(8, "little") + data)
        frames += len(scene.poses)
    return f"{len(scenes)} sequences, {frames} frames, sha256 {digest.hexdigest()[:12]}"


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


def train_step(model, optimizer, batch: Batch, margin: float,
               finite_check: distributed.DistInfo | None = None):
    """One optimizer step; returns ``(loss, parts, descriptors)`` (detached parts).

    Args:
        model: The (possibly DDP-wrapped) network.
        optimizer: Its optimizer.
        batch: The step's images and loss terms.
        margin: Non-match hinge margin.
        finite_check: When given, the loss is checked (over every rank of this process
            group) before the backward pass, and a NaN or infinite one raises
            ``_NonFiniteLoss`` with the weights left as they were.
    """
    if batch.groups is None:
        descriptors = model(batch.images)
    else:  # one forward pass per group: BatchNorm statistics per group
        descriptors = torch.cat([model(x) for x in batch.images.split(list(batch.groups))])
    loss, parts = total_loss(descriptors, batch.terms, margin)
    if finite_check is not None:
        value = float(distributed.mean_over_ranks(loss, finite_check))
        if not math.isfinite(value):
            raise _NonFiniteLoss(value)
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    optimizer.step()
    return loss.detach(), parts, descriptors


def _meta(config: TrainConfig, variant: str, dataset: Path, fingerprint: str, step: int,
          **extra) -> dict:
    return {
        "step": step,
        "variant": variant,
        "data": str(dataset),
        "dataset": fingerprint,
        "network": dataclasses.asdict(config.network) | {"weights_path": None},
        "train": config.to_dict(),
        **extra,
    }


def _resume(run_dir: Path, network, optimizer, schedule, config: TrainConfig,
            variant: str, fingerprint: str) -> tuple[int, float | None, dict | None]:
    """The step to go on from, the training seconds already spent (0, 0.0 for a new run;
    ``None`` for a checkpoint written before the seconds were recorded) and the run's
    ``init`` record (``--init-from``; None for a new run or one without)."""
    stem = latest_checkpoint(run_dir)
    if stem is None:
        return 0, 0.0, None
    weights, meta, opt_state = load_checkpoint(stem, with_optimizer=True)
    saved = dict(meta.get("train", {}))
    saved.setdefault("network", meta.get("network", {}))  # an older run's record
    for key in ("variant", "dataset"):  # not recorded by older runs: not compared
        if key in meta:
            saved[key] = meta[key]
    current = config.to_dict() | {"variant": variant, "dataset": fingerprint}
    changed = resume_conflicts(saved, current)
    if changed:
        raise CheckpointError(
            f"{stem}.json: the run was started with other training settings "
            f"({'; '.join(changed)}); give the same ones to resume, or another --out to "
            f"start afresh")
    network.load_state_dict(weights)
    optimizer.load_state_dict(opt_state)
    schedule.load_state_dict(meta["scheduler"])
    log.info("resumed from %s (step %d)", stem, meta["step"])
    seconds = meta.get("metrics", {}).get("train_seconds")
    return int(meta["step"]), None if seconds is None else float(seconds), meta.get("init")


def _match_count(batch: Batch) -> int:
    """Match pairs in this process's batch (every variant's, as the loss sees them)."""
    return sum(len(term) for term in batch.terms if term.kind in ("match", "softmax"))


def _any_match(batch: Batch, info: distributed.DistInfo) -> bool:
    """Whether any process's batch holds a match pair (every rank gets the same answer)."""
    count = _match_count(batch)
    total = distributed.mean_over_ranks(torch.tensor(float(count), device=info.device), info)
    return float(total) > 0


def _no_matches(dataset: Path, steps: int) -> TrainingError:
    return TrainingError(
        f"{dataset}: the first {steps} training step(s) found no match between their two "
        f"frames, so the network would learn nothing; most likely the depth PNGs are not in "
        f"millimetres (e.g. metres stored as uint16), or camera_info.yaml or the poses are "
        f"wrong: run `cadon-viz check {dataset}`")


def _diverged(out: Path, step: int, problem: str, config: TrainConfig) -> TrainingError:
    kept = latest_checkpoint(out)
    where = (f"the last finite checkpoint {kept} is kept" if kept is not None
             else "no checkpoint was written before it")
    return TrainingError(
        f"{out}: training stopped at step {step}: {problem}; {where} and nothing after it "
        f"was saved; try a lower --lr (now {config.lr}) in another --out")


def _check_weights(network, out: Path, step: int, config: TrainConfig,
                   info: distributed.DistInfo) -> None:
    """Raises :class:`TrainingError` before a checkpoint of non-finite weights is written."""
    bad = non_finite(network.state_dict())
    flag = distributed.mean_over_ranks(
        torch.tensor(0.0 if bad is None else 1.0, device=info.device), info)
    if float(flag) > 0:
        problem = (f"weight tensor {bad[0]!r} holds NaN or inf ({bad[1]} of {bad[2]} values)"
                   if bad is not None else "another process's weights hold NaN or inf")
        raise _diverged(out, step, problem, config)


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

    started = time.time()
    check_device(config.device)
    info = distributed.setup(config.device)
    out = Path(out)
    try:
        ds = Dataset.open(dataset)
        fingerprint = dataset_fingerprint(ds)
        torch.manual_seed(config.seed)  # identical initialisation on every rank
        network = DenseObjectNet(config.network).to(info.device)
        optimizer, schedule = make_optimizer(network, config)
        start, seconds_before, init = _resume(out, network, optimizer, schedule, config,
                                              variant, fingerprint)
        if config.init_from and start == 0:  # a resumed run's checkpoint holds the weights
            init = load_initial_weights(config.init_from, network,
                                        dataclasses.asdict(config.network))
            log.info("weights from %s (step %s), not the initialisation above", init["path"],
                     init["step"])
        if info.is_main:  # what a killed checkpoint write left
            for folder in (out, checkpoint_dir(out)):
                remove_stale_temporaries(folder, before=started)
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
        matched = False  # whether any of this invocation's steps found a match
        watch = min(ZERO_MATCH_STEPS, config.iterations - start)
        loop_started = time.perf_counter()

        def metrics() -> dict[str, float | None]:
            """The loss and the wall seconds of the steps so far over every invocation (what
            an equal-wall-time comparison reads; None after a resume from an older run)."""
            spent = None if seconds_before is None else (
                seconds_before + time.perf_counter() - loop_started)
            return {"loss": final_loss, "train_seconds": spent}

        for step in range(start, config.iterations):
            batch = sampler.sample(step, step_random(config.seed, step, info.rank, info.device))
            try:
                loss, parts, descriptors = train_step(model, optimizer, batch, config.margin,
                                                      finite_check=info)
            except _NonFiniteLoss as e:
                raise _diverged(out, step + 1, f"the loss is {e.value} (not finite)",
                                config) from None
            schedule.step()
            window.append(loss)
            done = step + 1
            if not matched and done - start <= watch:
                matched = _any_match(batch, info)
                if not matched and done - start == watch:
                    raise _no_matches(dataset, watch)
            if done % config.log_every == 0 or done == config.iterations:
                mean = float(torch.stack(window).mean())
                first_loss = mean if math.isnan(first_loss) else first_loss
                final_loss, window = mean, []
                values = {"total": mean} | {k: float(v) for k, v in parts.items()}
                values["lr"] = schedule.get_last_lr()[0]
                logger.scalars(done, values)
                bar.set_postfix(loss=f"{mean:.4f}", matches=_match_count(batch))
            if done % config.image_log_every == 0 or done == 1:
                logger.images(done, batch.images, descriptors, batch.terms[0])
            bar.update(1)
            if done % config.checkpoint_every == 0 or done == config.iterations:
                _check_weights(network, out, done, config, info)
            if info.is_main and (done % config.checkpoint_every == 0
                                 or done == config.iterations):
                save_checkpoint(
                    step_stem(out, done), network.state_dict(),
                    _meta(config, variant, dataset, fingerprint, done,
                          scheduler=schedule.state_dict(), metrics=metrics(), init=init),
                    optimizer.state_dict(),
                )
                prune_checkpoints(out, config.keep_checkpoints)
        bar.close()
        final = max(start, config.iterations)
        model_json = out / "model.json"
        if info.is_main:
            save_checkpoint(
                out / "model", network.state_dict(),
                _meta(config, variant, dataset, fingerprint, final, metrics=metrics(),
                      init=init),
            )
        logger.close()
        distributed.barrier(info)
        checksum = sum(float(p.detach().double().sum()) for p in network.parameters())
        return TrainResult(model_json, start, final, first_loss, final_loss, checksum)
    finally:
        distributed.teardown(info)
