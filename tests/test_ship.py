"""Shipping a run: fp16 weights that load and describe like the run, and a model card."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cadon_viz.cli import main
from cadon_viz.model.infer import DescriptorModel
from cadon_viz.model.network import NetworkConfig
from cadon_viz.testing import write_sphere_scene
from cadon_viz.train.config import TrainConfig
from cadon_viz.train.loop import run_training


def test_ship_writes_fp16_weights_and_a_card(tmp_path):
    data = tmp_path / "ds"
    write_sphere_scene(data / "s", n_frames=4, width=48, height=36)
    run_training(data, tmp_path / "run", "don", TrainConfig(
        iterations=2, network=NetworkConfig(backbone="resnet18", imagenet=False)),
        progress=False)
    metrics = tmp_path / "eval" / "metrics.json"
    metrics.parent.mkdir()
    diff = {"under_0.05": {"difference": 0.02, "low": 0.01, "high": 0.03}}
    metrics.write_text(json.dumps({
        "multi_object": {"don:run": {"median": 0.1, "pairs": 9, "ci95": {"median": [0, 1]}}},
        "paired": {"multi_object": {"don:run - don": diff, "other - don": diff}}}))
    (metrics.parent / "command.txt").write_text("cadon-viz eval correspondence --x\n")
    out = tmp_path / "ckpt" / "don_test"
    with pytest.raises(SystemExit) as e:
        main(["ship", str(tmp_path / "run"), "--out", str(out), "--metrics", str(metrics)])
    assert e.value.code == 0
    shipped = DescriptorModel.load(out.with_suffix(".safetensors"))
    card = shipped.meta["card"]
    assert card["dtype"] == "float16" and card["iterations"] == 2 and card["variant"] == "don"
    assert card["resolution"] == [48, 36] and card["metrics"]["multi_object"]["pairs"] == 9
    assert card["metrics"]["multi_object"]["ci95"]["median"] == [0, 1]
    assert card["metrics"]["paired"] == {"multi_object": {"don:run - don": diff}}
    assert card["metrics_command"] == "cadon-viz eval correspondence --x"
    from safetensors.torch import load_file

    assert {str(v.dtype) for v in load_file(out.with_suffix(".safetensors")).values()
            if v.is_floating_point()} == {"torch.float16"}
    original = DescriptorModel.load(tmp_path / "run")
    image = np.random.default_rng(0).integers(0, 255, (1, 36, 48, 3), dtype=np.uint8)
    diff = (shipped.describe(image) - original.describe(image)).abs().max().item()
    assert diff < 0.02, diff
    with pytest.raises(SystemExit) as e:
        main(["ship", str(tmp_path / "nowhere"), "--out", str(out)])
    assert e.value.code == 1
