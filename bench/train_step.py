"""Benchmark: one full training step against the network's pure forward + backward.

The full step samples a frame pair, finds correspondences, augments, runs the
network, sums the loss terms, back-propagates and steps Adam (with the
learning-rate schedule). The pure network runs forward + backward of a trivial
loss on the same images. Data is generated (an analytic textured scene in a
temporary folder), so no argument is needed. The network's forward + backward FLOPs
(torch's FLOP counter) come with the times. The last stdout line is JSON.

    .venv/bin/python bench/train_step.py [--device cuda] [--height 120 --width 160]
    .venv/bin/python bench/train_step.py --decoder fpn --norm group
    .venv/bin/python bench/network_cost.py    # the decoders and norms side by side
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import torch
import tyro
from torch.utils.flop_counter import FlopCounterMode

from cadon_viz.data import Dataset
from cadon_viz.model.loss import total_loss
from cadon_viz.model.network import DenseObjectNet, NetworkConfig
from cadon_viz.testing.textured import write_textured_dataset
from cadon_viz.train.config import TrainConfig
from cadon_viz.train.loop import make_optimizer
from cadon_viz.train.variants import VariantContext, make_variant, step_random


@dataclass(frozen=True)
class TrainStepBenchConfig:
    """Options of the training-step benchmark."""

    device: str = "cuda" if torch.cuda.is_available() else "cpu"
    """Torch device the step runs on."""
    backbone: str = "resnet34"
    """ResNet backbone of the Dense Object Net."""
    height: int = 120
    """Image height (pixels)."""
    width: int = 160
    """Image width (pixels)."""
    batch_pairs: int = 1
    """Image pairs per step (TrainConfig.batch_size)."""
    decoder: Literal["dilated", "fpn"] = "dilated"
    """The network's decoder (NetworkConfig.decoder)."""
    norm: Literal["batch", "group"] = "batch"
    """The network's normalisation (NetworkConfig.norm)."""
    repeats: int = 12
    """Timed steps of each kind."""


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def network_gflops(network: torch.nn.Module, images: torch.Tensor) -> float:
    """GFLOPs of one forward + backward of ``network`` on ``images`` (torch's counter)."""
    with FlopCounterMode(display=False) as counter:
        network(images).square().mean().backward()
    network.zero_grad(set_to_none=True)
    return counter.get_total_flops() / 1e9


def make_steps(args: TrainStepBenchConfig, root: Path, device: torch.device):
    """The timed full training step and pure network step of ``args``' network.

    Returns:
        ``(full_step(step) -> s, net_step() -> s, sample(step) -> s, gflops)``.
    """
    config = TrainConfig(
        height=args.height, width=args.width, batch_size=args.batch_pairs,
        network=NetworkConfig(backbone=args.backbone, imagenet=False, decoder=args.decoder,
                              norm=args.norm),
    )
    network = DenseObjectNet(config.network).to(device).train()
    optimizer, schedule = make_optimizer(network, config)
    sampler = make_variant("don", VariantContext(Dataset.open(root), config, device))

    def full_step(step: int) -> float:
        _sync(device)
        t0 = time.perf_counter()
        batch = sampler.sample(step, step_random(0, step, 0, device))
        descriptors = network(batch.images)
        loss, _ = total_loss(descriptors, batch.terms, config.margin)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        schedule.step()
        _sync(device)
        return time.perf_counter() - t0

    images = sampler.sample(0, step_random(0, 0, 0, device)).images

    def net_step() -> float:
        _sync(device)
        t0 = time.perf_counter()
        descriptors = network(images)
        network.zero_grad(set_to_none=True)
        descriptors.square().mean().backward()
        _sync(device)
        return time.perf_counter() - t0

    def sample(step: int) -> float:
        _sync(device)
        t0 = time.perf_counter()
        sampler.sample(step, step_random(0, step, 0, device))
        _sync(device)
        return time.perf_counter() - t0

    gflops = network_gflops(network, images)
    for step in range(3):  # warm-up (and fill the frame cache)
        full_step(step), net_step()
    for step in range(12):  # every frame cached, so disk reads are not timed
        sample(step)
    return full_step, net_step, sample, gflops


def main() -> None:
    args = tyro.cli(TrainStepBenchConfig, description=__doc__.splitlines()[0])
    device = torch.device(args.device)
    torch.manual_seed(0)
    with tempfile.TemporaryDirectory() as tmp:
        root = write_textured_dataset(Path(tmp) / "data", n_scenes=1, n_frames=12,
                                      width=args.width, height=args.height)
        full_step, net_step, sample, gflops = make_steps(args, root, device)
        step_times, net_times = [], []
        for i in range(args.repeats):  # interleaved, so drift hits both alike
            step_times.append(full_step(100 + i))
            net_times.append(net_step())
        sample_times = [sample(200 + i) for i in range(args.repeats)]
    step_s, net_s = statistics.median(step_times), statistics.median(net_times)
    result = {
        "step_over_net": round(step_s / net_s, 4),
        "step_s": round(step_s, 5),
        "net_s": round(net_s, 5),
        "sample_s": round(statistics.median(sample_times), 5),
        "device": str(device) if device.type == "cpu" else torch.cuda.get_device_name(device),
        "backbone": args.backbone,
        "decoder": args.decoder,
        "norm": args.norm,
        "fwd_bwd_gflops": round(gflops, 3),
        "height": args.height,
        "width": args.width,
        "batch_pairs": args.batch_pairs,
        "threads": torch.get_num_threads(),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
