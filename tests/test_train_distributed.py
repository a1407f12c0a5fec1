"""DDP training with two CPU processes on gloo."""

from __future__ import annotations

import json
import os
import socket
from pathlib import Path

import pytest
import torch
import torch.multiprocessing as mp

from cadon_viz.model.infer import DescriptorModel
from cadon_viz.model.network import NetworkConfig
from cadon_viz.testing.textured import write_textured_scene
from cadon_viz.train.config import TrainConfig


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _worker(rank: int, world: int, port: int, dataset: str, out: str, sums: str) -> None:
    os.environ.update(RANK=str(rank), WORLD_SIZE=str(world), LOCAL_RANK=str(rank),
                      MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    torch.set_num_threads(1)
    from cadon_viz.train.loop import run_training

    config = TrainConfig(iterations=3, height=32, width=40, checkpoint_every=2, device="cpu",
                         network=NetworkConfig(backbone="resnet18", imagenet=False))
    result = run_training(Path(dataset), Path(out), "don", config, progress=False)
    Path(sums, f"rank{rank}.json").write_text(json.dumps(result.weights_checksum))


@pytest.mark.slow
def test_two_process_ddp_on_gloo(tmp_path):
    write_textured_scene(tmp_path / "data" / "s", n_frames=6, width=40, height=32)
    sums = tmp_path / "sums"
    sums.mkdir()
    mp.spawn(_worker, args=(2, _free_port(), str(tmp_path / "data"), str(tmp_path / "run"),
                            str(sums)), nprocs=2, join=True)
    meta = json.loads((tmp_path / "run" / "model.json").read_text())
    assert meta["step"] == 3
    assert (tmp_path / "run" / "checkpoints" / "step_000002.json").exists()
    rank0, rank1 = (json.loads((sums / f"rank{r}.json").read_text()) for r in (0, 1))
    assert rank0 == pytest.approx(rank1, rel=1e-9)  # gradients were all-reduced
    saved = DescriptorModel.load(tmp_path / "run", "cpu").network
    assert sum(float(p.detach().double().sum()) for p in saved.parameters()) == pytest.approx(rank0)
