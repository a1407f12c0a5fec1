"""Benchmark: inference throughput (images/s) of ``DescriptorModel.describe`` at 640x480,
plus the per-click best match time. The last stdout line is JSON.

    .venv/bin/python bench/describe.py [--device cuda] [--batch 4] [--backbone resnet34]
"""

from __future__ import annotations

import json
import logging
import statistics
import time
from dataclasses import dataclass

import torch
import tyro

from cadon_viz.model.infer import DescriptorModel
from cadon_viz.model.network import DenseObjectNet, NetworkConfig
from cadon_viz.model.query import best_match


@dataclass(frozen=True)
class DescribeBenchConfig:
    """Options of the describe benchmark."""

    device: str = "cuda" if torch.cuda.is_available() else "cpu"
    """Torch device the network runs on."""
    backbone: str = "resnet34"
    """ResNet backbone of the Dense Object Net."""
    batch: int | None = None
    """Images per ``describe`` call (default: 8 on a GPU, 1 on the CPU)."""
    repeats: int | None = None
    """Timed calls (default: 20 on a GPU, 4 on the CPU)."""


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def main() -> None:
    args = tyro.cli(DescribeBenchConfig, description=__doc__.splitlines()[0])
    logging.disable(logging.WARNING)  # the random-initialisation notice
    device = torch.device(args.device)
    gpu = device.type == "cuda"
    batch = args.batch or (8 if gpu else 1)
    repeats = args.repeats or (20 if gpu else 4)
    torch.manual_seed(0)
    net = DenseObjectNet(NetworkConfig(backbone=args.backbone, imagenet=False))
    model = DescriptorModel.wrap(net, device)
    images = torch.randint(0, 256, (batch, 480, 640, 3), dtype=torch.uint8)
    for _ in range(2):
        model.describe(images)
    _sync(device)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        desc = model.describe(images)
        _sync(device)
        times.append(time.perf_counter() - t0)
    per_batch = statistics.median(times)
    query = desc[0][:, 240, 320]
    click = []
    for _ in range(20):
        _sync(device)
        t0 = time.perf_counter()
        best_match(query, desc[-1])
        _sync(device)
        click.append(time.perf_counter() - t0)
    print(json.dumps({
        "images_per_s": round(batch / per_batch, 3),
        "batch": batch,
        "batch_s": round(per_batch, 5),
        "best_match_ms": round(1000 * statistics.median(click), 3),
        "dtype": str(model.dtype).removeprefix("torch."),
        "device": torch.cuda.get_device_name(device) if gpu else "cpu",
        "backbone": args.backbone,
        "threads": torch.get_num_threads(),
    }))


if __name__ == "__main__":
    main()
