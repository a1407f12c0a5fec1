"""The learned featurisers: ``masked-descriptor`` (a DON checkpoint) and ``contrastive``."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from cadon_viz.data import Dataset
from cadon_viz.eval.classify import classify_table
from cadon_viz.graph.features import FeaturiserConfig, FeaturiserError, make_featuriser
from cadon_viz.graph.learned_features import (
    ContrastiveConfig,
    ContrastiveFeaturiser,
    augment,
    masked_descriptor_summary,
    nt_xent,
    sample_pairs,
)
from cadon_viz.testing import write_sphere_scene

TINTS = {"red_0": ((1.0, 0.2, 0.2), "red"), "red_1": ((0.8, 0.3, 0.1), "red"),
         "blue_0": ((0.2, 0.2, 1.0), "blue"), "blue_1": ((0.1, 0.5, 0.9), "blue")}


@pytest.fixture(scope="module")
def spheres(tmp_path_factory) -> Dataset:
    """2 categories x 2 instances x 2 sequences; a sequence's lighting dims its tint a bit."""
    root = tmp_path_factory.mktemp("spheres")
    for name, (tint, category) in TINTS.items():
        for seq in range(2):
            dimmed = tuple(c * (1.0 - 0.2 * seq) for c in tint)
            write_sphere_scene(root / f"{name}_seq{seq}", n_frames=6, width=48, height=36,
                               tint=dimmed, object_name=name, category=category)
    return Dataset.open(root)


def sequences_of(ds: Dataset) -> list[list]:
    return [list(s.frames) for s in ds.training_sequences()]


def frames_and_ids(seqs: list[list]) -> tuple[list, np.ndarray]:
    frames = [f for s in seqs for f in s]
    return frames, np.array([i for i, s in enumerate(seqs) for _ in s])


def featurise(featuriser, frames) -> np.ndarray:
    return featuriser([f.rgb() for f in frames], [f.mask() for f in frames])


# --------------------------------------------------------------------------- masked descriptor


@pytest.fixture(scope="module")
def don_run(tmp_path_factory):
    """A run folder holding an untrained resnet18 DON with D = 3 as its final model."""
    from cadon_viz.model.checkpoint import save_checkpoint
    from cadon_viz.model.network import DenseObjectNet, NetworkConfig

    run = tmp_path_factory.mktemp("don_run")
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        net = DenseObjectNet(NetworkConfig("resnet18", descriptor_dim=3, imagenet=False))
    meta = {"step": 1, "network": {"backbone": "resnet18", "descriptor_dim": 3}}
    save_checkpoint(run / "model", net.state_dict(), meta)
    return run


def test_summary_is_order_aware_and_exact_on_a_constant_image():
    mask = torch.zeros(16, 16, dtype=torch.bool)
    mask[4:12, 4:12] = True
    const = torch.tensor([1.0, -2.0, 0.5]).view(3, 1, 1).expand(3, 16, 16)
    s = masked_descriptor_summary(const, mask, grid=4)
    assert s.shape == (3 * 16 + 16 + 6,)
    cells, cover = s[:48].view(3, 4, 4), s[48:64].view(4, 4)
    assert torch.all(cover > 0)  # the padded window still overlaps the object in every cell
    assert torch.allclose(cells, const[:, :4, :4])
    assert torch.allclose(s[64:67], 4 * torch.tensor([1.0, -2.0, 0.5]))
    assert torch.allclose(s[67:], torch.zeros(3))
    # left half a, right half b, and its mirror: same mean/std, different layout
    halves = torch.zeros(3, 16, 16)
    halves[0, :, 8:] = 1.0
    a = masked_descriptor_summary(halves, mask, grid=4)
    b = masked_descriptor_summary(halves.flip(-1), mask, grid=4)
    assert torch.allclose(a[64:], b[64:]) and not torch.allclose(a[:48], b[:48])
    empty = masked_descriptor_summary(const, torch.zeros(16, 16, dtype=torch.bool), grid=4)
    assert torch.isfinite(empty).all()  # an empty mask summarises the whole image


def test_masked_descriptor_features(don_run, spheres):
    frames = list(spheres.training_sequences()[0].frames)[:3]
    rgbs, masks = [f.rgb() for f in frames], [f.mask() for f in frames]
    feat = make_featuriser("masked-descriptor", FeaturiserConfig(weights=don_run))
    x = feat(rgbs, masks)
    assert x.shape == (3, feat.dim) and feat.dim == 3 * 64 + 64 + 6
    assert x.dtype == np.float32 and np.isfinite(x).all()
    again = make_featuriser("masked-descriptor",
                            FeaturiserConfig(weights=don_run / "model.safetensors"))
    assert np.array_equal(again(rgbs, masks), x)
    shifted = [np.roll(m, 5, axis=1) for m in masks]
    assert not np.allclose(feat(rgbs, shifted), x, atol=1e-4)
    half = [m & (np.arange(m.shape[1]) < m.shape[1] // 2) for m in masks]
    assert not np.allclose(feat(rgbs, half), x, atol=1e-4)


def test_masked_descriptor_needs_a_checkpoint(tmp_path):
    with pytest.raises(FeaturiserError, match="needs a trained DON"):
        make_featuriser("masked-descriptor")
    missing = tmp_path / "no_run" / "model.safetensors"
    with pytest.raises(FeaturiserError, match="does not exist") as e:
        make_featuriser("masked-descriptor", FeaturiserConfig(weights=missing))
    assert str(missing) in str(e.value)
    with pytest.raises(FeaturiserError, match="cannot load"):
        make_featuriser("masked-descriptor", FeaturiserConfig(weights=tmp_path))


# --------------------------------------------------------------------------- contrastive pieces


def test_sample_pairs_stay_within_a_sequence():
    counts = torch.tensor([3, 1, 5, 2])
    starts = torch.cumsum(counts, 0) - counts
    seq_of = torch.repeat_interleave(torch.arange(4), counts)
    gen = torch.Generator().manual_seed(0)
    for _ in range(50):
        a, b = sample_pairs(starts, counts, 4, gen)
        assert torch.equal(seq_of[a], seq_of[b]) and len(set(seq_of[a].tolist())) == 4
        several = counts[seq_of[a]] > 1
        assert torch.all(a[several] != b[several]) and torch.all(a[~several] == b[~several])


def test_augment_keeps_background_black_and_nt_xent_prefers_pairs():
    crops = torch.zeros(6, 3, 32, 32)
    crops[:, :, 8:24, 8:24] = torch.rand(6, 3, 1, 1) * 0.8 + 0.1
    out = augment(crops, torch.Generator().manual_seed(1))
    assert out.shape == crops.shape and out.min() >= 0 and out.max() <= 1
    assert torch.all(out[:, :, :2, :2] == 0)
    grey = augment(crops, torch.Generator().manual_seed(1), grey_prob=1.0)
    assert torch.allclose(grey[:, 0], grey[:, 1]) and torch.allclose(grey[:, 1], grey[:, 2])
    z = torch.randn(8, 16, generator=torch.Generator().manual_seed(2))
    assert nt_xent(z, z + 0.01, 0.1) < nt_xent(z, z.roll(1, 0), 0.1)


# --------------------------------------------------------------------------- contrastive CNN

# The spheres differ only in colour, so these views are never turned grey (the default greys
# half of them, which helps real objects whose categories differ in shape).
FAST = replace(ContrastiveConfig(), steps=60, grey_prob=0.0)


@pytest.fixture(scope="module")
def fitted(spheres) -> ContrastiveFeaturiser:
    feat = ContrastiveFeaturiser(FAST)
    feat.fit(sequences_of(spheres))
    return feat


def test_contrastive_is_registered_and_needs_fit(spheres):
    feat = make_featuriser("contrastive", FeaturiserConfig(seed=3))
    assert isinstance(feat, ContrastiveFeaturiser) and feat.config.seed == 3
    assert feat.config.grey_prob == 0.5 and feat.config.threads == 1
    frames = sequences_of(spheres)[0][:2]
    with pytest.raises(FeaturiserError, match="before fit"):
        featurise(feat, frames)
    with pytest.raises(FeaturiserError, match="two non-empty sequences"):
        feat.fit([frames])


def test_contrastive_separates_sequences(fitted, spheres):
    frames, ids = frames_and_ids(sequences_of(spheres))
    x = featurise(fitted, frames)
    assert x.shape == (len(frames), 128) and x.dtype == np.float32
    assert np.allclose(np.linalg.norm(x, axis=1), 1.0, atol=1e-5)
    distance = 1.0 - x @ x.T
    same = ids[:, None] == ids[None]
    off = ~np.eye(len(x), dtype=bool)
    intra, inter = distance[same & off].mean(), distance[~same].mean()
    assert inter > 0.1 and inter > 5 * intra
    assert fitted.losses[-1] < fitted.losses[0]


def test_contrastive_fit_is_deterministic(fitted, spheres):
    frames = [s[0] for s in sequences_of(spheres)]
    again = ContrastiveFeaturiser(FAST)
    again.fit(sequences_of(spheres))
    assert again.losses == fitted.losses
    assert np.array_equal(featurise(again, frames), featurise(fitted, frames))
    other = ContrastiveFeaturiser(replace(FAST, seed=1, steps=5))
    other.fit(sequences_of(spheres))
    assert not np.allclose(featurise(other, frames), featurise(fitted, frames))


def test_contrastive_classifies_tinted_categories(spheres):
    results = classify_table(spheres, {"contrastive": ContrastiveFeaturiser(FAST)},
                             n_train=24, n_test=24, full_model=False)
    assert results["contrastive"]["category"]["accuracy"] >= 0.9  # chance: 0.5
