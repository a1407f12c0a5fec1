"""Checkpoints round trip through safetensors + JSON, optimizer state included."""

from __future__ import annotations

import json

import pytest
import torch

from cadon_viz.model.checkpoint import (
    CheckpointError,
    latest_checkpoint,
    load_checkpoint,
    prune_checkpoints,
    save_checkpoint,
    step_stem,
)
from cadon_viz.model.infer import DescriptorModel
from cadon_viz.model.network import DenseObjectNet, NetworkConfig

CONFIG = NetworkConfig(backbone="resnet18", descriptor_dim=3, imagenet=False)


def _trained_one_step():
    torch.manual_seed(0)
    net = DenseObjectNet(CONFIG)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3, weight_decay=1e-4)
    net(torch.rand(2, 3, 24, 32)).square().mean().backward()
    opt.step()
    return net, opt


def _meta(step):
    return {"step": step, "variant": "don", "network": {"backbone": "resnet18",
                                                         "descriptor_dim": 3}}


def test_round_trip_with_optimizer_state(tmp_path):
    net, opt = _trained_one_step()
    save_checkpoint(tmp_path / "ck", net.state_dict(), _meta(7), opt.state_dict())
    assert (tmp_path / "ck.safetensors").read_bytes()[8:9] == b"{"  # safetensors, not pickle
    weights, meta, opt_state = load_checkpoint(tmp_path / "ck.json", with_optimizer=True)
    assert meta["step"] == 7 and meta["format"] == "cadon-viz-checkpoint"
    fresh = DenseObjectNet(CONFIG)
    fresh.load_state_dict(weights)
    for (name, a), b in zip(net.state_dict().items(), fresh.state_dict().values(), strict=True):
        assert torch.equal(a, b), name
    fresh_opt = torch.optim.Adam(fresh.parameters(), lr=5.0)
    fresh_opt.load_state_dict(opt_state)
    assert fresh_opt.param_groups[0]["lr"] == 1e-3
    for pid, state in opt.state_dict()["state"].items():
        for key in ("exp_avg", "exp_avg_sq", "step"):
            assert torch.equal(state[key], fresh_opt.state_dict()["state"][pid][key])
    model = DescriptorModel.load(tmp_path / "ck", "cpu")
    x = torch.rand(1, 3, 24, 32)
    with torch.no_grad():
        assert torch.allclose(model.describe(x), net.eval()(x), atol=1e-6)


def test_latest_checkpoint_skips_uncommitted_and_pruning_keeps_newest(tmp_path):
    net, opt = _trained_one_step()
    for step in (5, 10, 15):
        save_checkpoint(step_stem(tmp_path, step), net.state_dict(), _meta(step))
    # a checkpoint interrupted before its JSON was written does not count
    (tmp_path / "checkpoints" / "step_000020.safetensors").write_bytes(b"partial")
    assert latest_checkpoint(tmp_path).name == "step_000015"
    prune_checkpoints(tmp_path, keep=2)
    left = sorted(p.name for p in (tmp_path / "checkpoints").glob("*.json"))
    assert left == ["step_000010.json", "step_000015.json"]
    assert DescriptorModel.load(tmp_path, "cpu").meta["step"] == 15  # run folder, no model.json


def test_bad_checkpoints_name_the_file(tmp_path):
    net, _ = _trained_one_step()
    save_checkpoint(tmp_path / "ck", net.state_dict(), _meta(1))
    with pytest.raises(CheckpointError, match="no optimizer state"):
        load_checkpoint(tmp_path / "ck", with_optimizer=True)
    (tmp_path / "ck.safetensors").write_bytes(b"\x00" * 20)
    with pytest.raises(CheckpointError, match="ck.safetensors"):
        load_checkpoint(tmp_path / "ck")
    (tmp_path / "ck.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="ck.json"):
        load_checkpoint(tmp_path / "ck")
    (tmp_path / "other.json").write_text(json.dumps({"step": 1}))
    with pytest.raises(CheckpointError, match="not a cadon-viz checkpoint"):
        load_checkpoint(tmp_path / "other")
    with pytest.raises(CheckpointError, match="no model.json"):
        DescriptorModel.load(tmp_path, "cpu")  # a folder with no run in it
