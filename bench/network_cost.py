"""Benchmark: the network choices of docs/training.md side by side, at two resolutions.

For each resolution, the dilated ResNet (the paper's) and the feature-pyramid decoder, each
with BatchNorm and GroupNorm: forward + backward GFLOPs and the seconds of a full training
step (DON's sampler, loss and Adam), timed interleaved so that load on the machine hits every
network alike. Ratios are against the dilated BatchNorm network at the same resolution: a
ratio of 0.3 means the same wall time buys 1 / 0.3 = 3.3x the steps. The last stdout line is
JSON.

    .venv/bin/python bench/network_cost.py [--sizes 160x120 320x240] [--repeats 6]
"""

from __future__ import annotations

import json
import statistics
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

import torch
import tyro
from train_step import TrainStepBenchConfig, make_steps  # bench/ is the script's folder

from cadon_viz.testing.textured import write_textured_dataset

NETWORKS = (("dilated", "batch"), ("dilated", "group"), ("fpn", "batch"), ("fpn", "group"))


@dataclass(frozen=True)
class NetworkCostConfig:
    """Options of the network-cost benchmark."""

    sizes: tuple[str, ...] = ("160x120", "320x240")
    """Resolutions, WIDTHxHEIGHT."""
    backbone: str = "resnet18"
    """ResNet backbone (the CPU recipe's)."""
    repeats: int = 6
    """Timed steps per network and resolution."""
    device: str = "cuda" if torch.cuda.is_available() else "cpu"
    """Torch device."""


def measure(size: str, args: NetworkCostConfig) -> dict[str, dict[str, float]]:
    """GFLOPs and median full-step seconds of every network of NETWORKS at ``size``."""
    width, height = (int(v) for v in size.split("x"))
    device = torch.device(args.device)
    base = TrainStepBenchConfig(device=args.device, backbone=args.backbone, height=height,
                                width=width, repeats=args.repeats)
    with tempfile.TemporaryDirectory() as tmp:
        root = write_textured_dataset(Path(tmp) / "data", n_scenes=1, n_frames=12,
                                      width=width, height=height)
        steps = {}
        for decoder, norm in NETWORKS:
            torch.manual_seed(0)
            steps[f"{decoder}-{norm}"] = make_steps(
                replace(base, decoder=decoder, norm=norm), root, device)
        times: dict[str, list[float]] = {name: [] for name in steps}
        for i in range(args.repeats):  # interleaved
            for name, (full_step, _, _, _) in steps.items():
                times[name].append(full_step(100 + i))
    reference = statistics.median(times["dilated-batch"])
    out = {}
    for name, (_, _, _, gflops) in steps.items():
        step_s = statistics.median(times[name])
        out[name] = {"gflops": round(gflops, 2), "step_s": round(step_s, 4),
                     "step_ratio": round(step_s / reference, 3),
                     "gflops_ratio": round(gflops / steps["dilated-batch"][3], 3)}
    return out


def main() -> None:
    args = tyro.cli(NetworkCostConfig, description=__doc__.splitlines()[0])
    result: dict = {"backbone": args.backbone, "threads": torch.get_num_threads(),
                    "device": args.device}
    for size in args.sizes:
        result[size] = measure(size, args)
        for name, row in result[size].items():
            print(f"{size} {name:14s} {row['gflops']:8.2f} GFLOP  {row['step_s']:.3f} s/step  "
                  f"x{row['step_ratio']:.2f} time, x{row['gflops_ratio']:.2f} FLOPs", flush=True)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
