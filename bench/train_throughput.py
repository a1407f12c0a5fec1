"""Benchmark: training steps per second of the protocol's layout against one process.

On a CPU the protocol (scripts/protocol_cans_books.sh) runs its trainings two at a time,
one thread each (``OMP_NUM_THREADS=1``), instead of one at a time on every core. This
script measures both layouts side by side on the same machine, with the same training
step (sampling, augmentation, network, loss, Adam), and prints the ratio of their total
steps per second. It also times the step with the network and its input in
``channels_last`` memory order, a candidate that is kept only where it measures faster.

The data is generated (textured synthetic sequences in a temporary folder), so no argument
is needed. The last stdout line is JSON.

    .venv/bin/python bench/train_throughput.py [--steps 12] [--processes 2]
"""

from __future__ import annotations

import dataclasses
import json
import multiprocessing as mp
import os
import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import torch
import tyro

from cadon_viz.data import Dataset
from cadon_viz.model.network import DenseObjectNet, NetworkConfig
from cadon_viz.testing.textured import write_textured_dataset
from cadon_viz.train.config import TrainConfig
from cadon_viz.train.loop import make_optimizer, train_step
from cadon_viz.train.variants import VariantContext, make_variant, step_random


@dataclass(frozen=True)
class ThroughputBenchConfig:
    """Options of the training-throughput benchmark."""

    backbone: str = "resnet18"
    """ResNet backbone of the Dense Object Net."""
    height: int = 120
    """Image height (pixels)."""
    width: int = 160
    """Image width (pixels)."""
    steps: int = 12
    """Timed steps per measurement."""
    processes: int = os.cpu_count() or 2
    """Training processes of the one-thread-each layout."""
    rounds: int = 2
    """Alternations of the layouts."""


def _steps_per_second(root: str, threads: int, steps: int, args: dict,
                      channels_last: bool = False, barrier=None) -> float:
    """Steps per second of ``steps`` timed training steps (after two warm-up steps)."""
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    config = TrainConfig(height=args["height"], width=args["width"],
                         network=NetworkConfig(backbone=args["backbone"], imagenet=False))
    device = torch.device("cpu")
    network = DenseObjectNet(config.network).train()
    if channels_last:
        network = network.to(memory_format=torch.channels_last)
    optimizer, schedule = make_optimizer(network, config)
    sampler = make_variant("don", VariantContext(Dataset.open(Path(root)), config, device))

    def step(i: int) -> None:
        batch = sampler.sample(i, step_random(0, i, 0, device))
        if channels_last:
            batch = dataclasses.replace(
                batch, images=batch.images.contiguous(memory_format=torch.channels_last))
        train_step(network, optimizer, batch, config.margin)
        schedule.step()

    for i in range(2):
        step(i)
    if barrier is not None:
        barrier.wait()  # every process starts timing together
    t0 = time.perf_counter()
    for i in range(steps):
        step(10 + i)
    return steps / (time.perf_counter() - t0)


def _worker(root, threads, steps, args, barrier, queue) -> None:
    queue.put(_steps_per_second(root, threads, steps, args, barrier=barrier))


def _parallel(root: str, processes: int, steps: int, args: dict) -> float:
    """Total steps per second of ``processes`` trainings side by side, one thread each."""
    context = mp.get_context("spawn")
    barrier, queue = context.Barrier(processes), context.Queue()
    workers = [context.Process(target=_worker, args=(root, 1, steps, args, barrier, queue))
               for _ in range(processes)]
    for w in workers:
        w.start()
    rates = [queue.get() for _ in workers]
    for w in workers:
        w.join()
    return sum(rates)


def main() -> None:
    args = tyro.cli(ThroughputBenchConfig, description=__doc__.splitlines()[0])
    shape = {"backbone": args.backbone, "height": args.height, "width": args.width}
    cores = os.cpu_count() or 1
    with tempfile.TemporaryDirectory() as tmp:
        root = str(write_textured_dataset(Path(tmp) / "data", n_scenes=2, n_frames=12,
                                          width=args.width, height=args.height))
        one, many, cl = [], [], []
        for _ in range(args.rounds):  # alternated, so drift in the machine's load hits all
            one.append(_steps_per_second(root, cores, args.steps, shape))
            cl.append(_steps_per_second(root, cores, args.steps, shape, channels_last=True))
            many.append(_parallel(root, args.processes, args.steps, shape))
            print(f"one process x {cores} threads {one[-1]:.2f} steps/s, channels_last "
                  f"{cl[-1]:.2f}, {args.processes} processes x 1 thread {many[-1]:.2f}",
                  flush=True)
    one_s, many_s, cl_s = (statistics.median(v) for v in (one, many, cl))
    print(json.dumps({
        "parallel_over_single": round(many_s / one_s, 3),
        "channels_last_over_contiguous": round(cl_s / one_s, 3),
        "single_steps_per_s": round(one_s, 3),
        "parallel_steps_per_s": round(many_s, 3),
        "channels_last_steps_per_s": round(cl_s, 3),
        "processes": args.processes, "threads_single": cores, **shape,
        "load_average_1min": round(os.getloadavg()[0], 2),
    }))


if __name__ == "__main__":
    main()
