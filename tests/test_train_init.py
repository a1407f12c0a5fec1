"""``--init-from``: a run that starts from a trained model's weights."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
import torch

from cadon_viz.model.checkpoint import CheckpointError, load_checkpoint
from cadon_viz.model.network import NetworkConfig
from cadon_viz.testing.textured import write_textured_scene
from cadon_viz.train.config import TrainConfig
from cadon_viz.train.init_weights import network_differences
from cadon_viz.train.loop import run_training

NET = NetworkConfig(backbone="resnet18", imagenet=False, descriptor_dim=8)
SOURCE = TrainConfig(iterations=3, lr=1e-3, augment=False, checkpoint_every=1000,
                     height=48, width=64, seed=3, network=NET)


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> tuple[Path, Path]:
    """The dataset (80x64 frames) and a 3-step run trained on it at 64x48."""
    root = tmp_path_factory.mktemp("init")
    write_textured_scene(root / "data" / "sphere", n_frames=6, width=80, height=64)
    run_training(root / "data", root / "source", config=SOURCE, progress=False)
    return root / "data", root / "source"


def _weights(run: Path) -> dict[str, torch.Tensor]:
    return load_checkpoint(run / "model")[0]


def test_a_run_starts_from_the_given_weights_at_another_size(runs, tmp_path):
    data, source = runs
    config = dataclasses.replace(SOURCE, iterations=1, lr=1e-7, height=None, width=None,
                                 seed=11, init_from=source)
    run_training(data, tmp_path / "init", config=config, progress=False)
    fresh = dataclasses.replace(config, init_from=None)
    run_training(data, tmp_path / "fresh", config=fresh, progress=False)
    before, after, other = (_weights(p) for p in (source, tmp_path / "init", tmp_path / "fresh"))
    convs = [k for k, v in before.items() if k.endswith(".weight") and v.ndim == 4]
    assert convs
    for key in convs:  # one Adam step moves a weight by about the learning rate
        assert torch.allclose(after[key], before[key], atol=1e-5), key
    assert max(float((other[k] - before[k]).abs().max()) for k in convs) > 1e-2
    meta = json.loads((tmp_path / "init" / "model.json").read_text())
    assert meta["init"]["path"] == str(source / "model")
    assert (meta["init"]["step"], meta["init"]["height"], meta["init"]["width"]) == (3, 48, 64)
    assert meta["init"]["train_seconds"] > 0
    assert meta["train"]["init_from"] == str(source)
    assert json.loads((tmp_path / "fresh" / "model.json").read_text())["init"] is None


def test_a_resumed_run_keeps_its_start_and_refuses_another(runs, tmp_path):
    data, source = runs
    config = dataclasses.replace(SOURCE, iterations=2, checkpoint_every=1, init_from=source)
    out = tmp_path / "run"
    run_training(data, out, config=config, progress=False)
    first = json.loads((out / "model.json").read_text())["init"]
    run_training(data, out, config=dataclasses.replace(config, iterations=3), progress=False)
    assert json.loads((out / "model.json").read_text())["init"] == first
    with pytest.raises(CheckpointError, match="init_from"):
        run_training(data, out, config=dataclasses.replace(config, iterations=4,
                                                           init_from=tmp_path / "other"),
                     progress=False)


def test_another_network_or_a_missing_model_is_refused_naming_the_file(runs, tmp_path):
    data, source = runs
    other = dataclasses.replace(NET, descriptor_dim=4)
    with pytest.raises(CheckpointError, match=r"model\.json.*descriptor_dim: 8 -> 4"):
        run_training(data, tmp_path / "a", progress=False, config=dataclasses.replace(
            SOURCE, network=other, init_from=source))
    with pytest.raises(CheckpointError, match="nowhere"):
        run_training(data, tmp_path / "b", progress=False, config=dataclasses.replace(
            SOURCE, init_from=tmp_path / "nowhere"))
    assert not (tmp_path / "a" / "model.json").exists()


def test_network_differences_names_each_field_and_skips_unrecorded_ones():
    wanted = dataclasses.asdict(NET)
    assert network_differences(wanted, wanted) == []
    saved = wanted | {"decoder": "fpn", "norm": "group"}
    assert network_differences(saved, wanted) == ["norm: 'group' -> 'batch'",
                                                  "decoder: 'fpn' -> 'dilated'"]
    assert network_differences({"backbone": "resnet18"}, wanted) == []
