"""The dilated ResNet descriptor network and its initialisation."""

from __future__ import annotations

import dataclasses
import logging

import pytest
import torch
import torchvision
from safetensors.torch import save_file
from torch import nn

from cadon_viz.model.network import DenseObjectNet, NetworkConfig


@pytest.fixture(autouse=True)
def empty_hub(tmp_path, monkeypatch):
    """A torch hub folder with no weights, so nothing depends on this machine's cache."""
    hub = tmp_path / "hub"
    (hub / "checkpoints").mkdir(parents=True)
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(hub))
    return hub


@pytest.mark.parametrize("backbone", ["resnet18", "resnet34", "resnet50"])
def test_output_stride_8_and_upsampled_to_input(backbone):
    net = DenseObjectNet(NetworkConfig(backbone=backbone, descriptor_dim=7, imagenet=False))
    x = torch.rand(1, 3, 50, 70)
    with torch.no_grad():
        assert net.features(x).shape == (1, 7, 7, 9)
        assert net(x).shape == (1, 7, 50, 70)
    convs = [m for m in net.layer4.modules() if isinstance(m, nn.Conv2d)]
    assert all(m.stride == (1, 1) for m in convs)
    assert {m.dilation for m in convs if m.kernel_size == (3, 3)} == {(2, 2), (4, 4)}
    assert all(m.padding == m.dilation for m in convs if m.kernel_size == (3, 3))


def test_any_descriptor_dim_and_normalisation_is_not_saved():
    net = DenseObjectNet(NetworkConfig(backbone="resnet18", descriptor_dim=3, imagenet=False))
    assert net(torch.rand(2, 3, 16, 24)).shape == (2, 3, 16, 24)
    assert "mean" not in net.state_dict() and "std" not in net.state_dict()
    with pytest.raises(ValueError, match="descriptor_dim"):
        DenseObjectNet(NetworkConfig(descriptor_dim=0, imagenet=False))
    with pytest.raises(ValueError, match="B, 3, H, W"):
        net(torch.rand(3, 16, 24))


def test_random_init_says_so_in_one_line(caplog):
    with caplog.at_level(logging.INFO, logger="cadon_viz.model.network"):
        net = DenseObjectNet(NetworkConfig(backbone="resnet18"))
    lines = [r for r in caplog.records if r.name == "cadon_viz.model.network"]
    assert len(lines) == 1 and "random initialisation" in lines[0].getMessage()
    assert net.init_source == "random"


@pytest.mark.parametrize("suffix", [".pth", ".safetensors"])
def test_weights_from_a_file(tmp_path, suffix):
    torch.manual_seed(3)
    reference = torchvision.models.resnet18(weights=None)
    path = tmp_path / f"weights{suffix}"
    state = {k: v.contiguous() for k, v in reference.state_dict().items()}
    torch.save(state, path) if suffix == ".pth" else save_file(state, str(path))
    net = DenseObjectNet(NetworkConfig(backbone="resnet18", weights_path=path))
    assert net.init_source == str(path)
    assert torch.equal(net.stem[0].weight, reference.conv1.weight)
    assert torch.equal(net.layer4[1].conv2.weight, reference.layer4[1].conv2.weight)


def test_weights_from_the_hub_cache(empty_hub):
    torch.manual_seed(4)
    reference = torchvision.models.resnet18(weights=None)
    torch.save(reference.state_dict(), empty_hub / "checkpoints" / "resnet18-f37072fd.pth")
    net = DenseObjectNet(NetworkConfig(backbone="resnet18"))
    assert net.init_source.endswith("resnet18-f37072fd.pth")
    assert torch.equal(net.stem[0].weight, reference.conv1.weight)


def test_bad_weight_files_are_named(tmp_path):
    missing = tmp_path / "nope.pth"
    with pytest.raises(FileNotFoundError, match="nope.pth"):
        DenseObjectNet(NetworkConfig(backbone="resnet18", weights_path=missing))
    garbage = tmp_path / "garbage.pth"
    garbage.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="garbage.pth"):
        DenseObjectNet(NetworkConfig(backbone="resnet18", weights_path=garbage))
    wrong = tmp_path / "r34.pth"
    torch.save(torchvision.models.resnet34(weights=None).state_dict(), wrong)
    with pytest.raises(ValueError, match="r34.pth"):
        DenseObjectNet(NetworkConfig(backbone="resnet18", weights_path=wrong))


# --------------------------------------------------------------------------- norm and decoder


def test_fpn_decoder_gives_stride_8_features_and_full_size_descriptors():
    from cadon_viz.model.network import PyramidDecoder

    net = DenseObjectNet(NetworkConfig(backbone="resnet18", descriptor_dim=7, imagenet=False,
                                       decoder="fpn")).eval()
    images = torch.rand(2, 3, 120, 160)
    with torch.no_grad():
        assert net.features(images).shape == (2, 7, 15, 20)
        assert net(images).shape == (2, 7, 120, 160)
    assert isinstance(net.decoder, PyramidDecoder)
    strides = [m.stride for m in net.layer4.modules() if isinstance(m, torch.nn.Conv2d)]
    assert (2, 2) in strides  # the plain ResNet keeps its strides


def test_group_norm_replaces_every_batch_norm_and_trains_at_batch_one():
    net = DenseObjectNet(NetworkConfig(backbone="resnet18", imagenet=False, norm="group"))
    kinds = {type(m).__name__ for m in net.modules()}
    assert "BatchNorm2d" not in kinds and "GroupNorm" in kinds
    out = net.train()(torch.rand(1, 3, 40, 48))
    out.square().mean().backward()
    assert all(p.grad is not None for p in net.head.parameters())


def test_imagenet_weights_load_into_the_group_norm_network(tmp_path):
    from torchvision import models

    reference = models.resnet18(weights=None)
    path = tmp_path / "resnet18.pth"
    torch.save(reference.state_dict(), path)
    net = DenseObjectNet(NetworkConfig(backbone="resnet18", imagenet=True, weights_path=path,
                                       norm="group"))
    assert net.init_source == str(path)
    assert torch.equal(net.stem[0].weight, reference.conv1.weight)
    assert torch.equal(net.stem[1].weight, reference.bn1.weight)  # affine weights carried


def test_a_saved_fpn_group_norm_network_is_rebuilt_as_it_was():
    from cadon_viz.model.infer import network_config_from_dict

    config = NetworkConfig(backbone="resnet18", imagenet=False, norm="group", decoder="fpn")
    rebuilt = network_config_from_dict(dataclasses.asdict(config))
    assert (rebuilt.norm, rebuilt.decoder) == ("group", "fpn")
    assert network_config_from_dict({"backbone": "resnet18"}).decoder == "dilated"
