"""Describing at the training size (cadon_viz.model.scale)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from cadon_viz.model.query import best_match
from cadon_viz.model.scale import (
    AtScale,
    AtTrainingSize,
    ByFrameKind,
    at_training_size,
    describe_as,
    resize_descriptors,
    resize_images,
    scaled_size,
    training_size,
)


class Pixels:
    """Descriptors = the image's own colours; records the sizes it was asked to describe."""

    def __init__(self, meta: dict | None = None):
        self.meta = meta or {}
        self.sizes: list[tuple[int, int]] = []

    def describe(self, images) -> torch.Tensor:
        x = torch.as_tensor(np.array(images) if isinstance(images, np.ndarray) else images)
        if x.dtype == torch.uint8:
            x = x.permute(0, 3, 1, 2).float() / 255.0
        self.sizes.append(tuple(x.shape[-2:]))
        return x


def ramp(height: int, width: int) -> np.ndarray:
    """``uint8 (1, H, W, 3)``: red grows with u, green with v (each pixel its own colour)."""
    v, u = np.mgrid[0:height, 0:width]
    rgb = np.stack([u / (width - 1), v / (height - 1), np.zeros_like(u, float)], axis=-1)
    return np.round(rgb * 255).astype(np.uint8)[None]


def test_training_size_is_read_from_the_checkpoint_json():
    assert training_size({"train": {"height": 120, "width": 160}}) == (120, 160)
    assert training_size({"train": {"height": None, "width": None}}) is None
    assert training_size({}) is None


def test_a_model_trained_at_the_frames_size_is_used_as_it_is():
    model = Pixels({"train": {"height": None, "width": None}})
    assert at_training_size(model) is model


def test_frames_are_described_at_the_training_size_and_answered_at_their_own():
    model = Pixels({"train": {"height": 60, "width": 80}})
    describer = at_training_size(model)
    assert isinstance(describer, AtTrainingSize)
    out = describer.describe(ramp(240, 320))
    assert model.sizes == [(60, 80)]
    assert out.shape == (1, 3, 240, 320) and out.dtype == torch.float32


def test_a_frame_of_the_training_size_is_not_resized():
    model = Pixels()
    out = AtTrainingSize(model, 60, 80).describe(ramp(60, 80))
    assert model.sizes == [(60, 80)]
    assert torch.equal(out, torch.as_tensor(ramp(60, 80)).permute(0, 3, 1, 2).float() / 255)


def test_the_best_match_through_the_smaller_size_stays_on_the_queried_pixel():
    """Resizing down and back keeps the pixel grid: a query's own colour is found within a
    pixel of where it was taken (at an eighth of the size, the other corner convention would
    move it by two to three pixels)."""
    full = ramp(240, 320)
    exact = Pixels().describe(full)[0]
    through = AtTrainingSize(Pixels(), 30, 40).describe(full)[0]
    for u, v in [(40, 30), (161, 119), (270, 200)]:
        (mu, mv), _ = best_match(exact[:, v, u], through)
        assert abs(mu - u) <= 1.5 and abs(mv - v) <= 1.5, (u, v, mu, mv)


def test_the_evaluation_and_the_app_describe_a_checkpoint_at_its_training_size(tmp_path):
    """A run trained with --height 24 --width 32, loaded by `cadon-viz eval` and by the app,
    describes a 48x64 frame at 24x32 and answers at 48x64."""
    from cadon_viz.eval.methods import load_methods
    from cadon_viz.model.checkpoint import save_checkpoint
    from cadon_viz.model.network import DenseObjectNet, NetworkConfig
    from cadon_viz.viz.models import load_models

    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        net = DenseObjectNet(NetworkConfig("resnet18", descriptor_dim=3, imagenet=False))
    meta = {"step": 1, "network": {"backbone": "resnet18", "descriptor_dim": 3},
            "train": {"height": 24, "width": 32}}
    save_checkpoint(tmp_path / "run" / "model", net.state_dict(), meta)
    frame = ramp(48, 64)
    for describer in (*load_methods((tmp_path / "run",), daisy=False).values(),
                      load_models([tmp_path / "run"], device="cpu")[0].model):
        assert isinstance(describer, AtTrainingSize)
        assert (describer.height, describer.width) == (24, 32)
        out = describer.describe(frame)
        assert out.shape == (1, 3, 48, 64)
        small = describer.model.describe(resize_images(frame, 24, 32))
        assert torch.allclose(out, resize_descriptors(small, 48, 64), atol=1e-5)


def test_scaled_size_rounds_to_the_stride_and_keeps_one_cell():
    assert scaled_size((120, 160), 2.0) == (240, 320)
    assert scaled_size((120, 160), 1.7) == (208, 272)
    assert scaled_size((12, 16), 0.1) == (8, 8)


def test_at_scale_describes_at_a_multiple_of_the_training_size_and_answers_at_the_image():
    model = Pixels({"train": {"height": 24, "width": 32}})
    out = AtScale(model, 2.0).describe(ramp(96, 128))
    assert model.sizes == [(48, 64)] and out.shape == (1, 3, 96, 128)
    plain = Pixels({"train": {"height": None, "width": None}})  # trained at the frames' size
    AtScale(plain, 0.5).describe(ramp(96, 128))
    assert plain.sizes == [(48, 64)]
    same = Pixels({"train": {"height": 48, "width": 64}})
    assert torch.equal(AtScale(same, 2.0).describe(ramp(96, 128)), same.describe(ramp(96, 128)))
    with pytest.raises(ValueError, match="> 0"):
        AtScale(model, 0.0)


def test_clutter_frames_go_to_the_clutter_describer_only():
    frames, clutter = Pixels(), Pixels({"train": {"height": 24, "width": 32}})
    both = ByFrameKind(frames, AtScale(clutter, 2.0))
    describe_as(both, ramp(96, 128), clutter=False)
    assert frames.sizes == [(96, 128)] and clutter.sizes == []
    describe_as(both, ramp(96, 128), clutter=True)
    assert frames.sizes == [(96, 128)] and clutter.sizes == [(48, 64)]
    alone = Pixels()  # a describer without a clutter rule describes clutter as any frame
    describe_as(alone, ramp(96, 128), clutter=True)
    assert alone.sizes == [(96, 128)]
