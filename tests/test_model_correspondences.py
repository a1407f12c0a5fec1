"""Correspondence sampling against exact ray-cast geometry, with occlusion."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from cadon_viz.data import Dataset, DatasetError
from cadon_viz.geometry import invert_transform, look_at, project, transform_points
from cadon_viz.model.correspondences import (
    SamplingConfig,
    sample_correspondences,
    valid_pair_matrix,
)
from cadon_viz.testing.textured import render, write_textured_scene
from cadon_viz.train.frames import FrameStore, PairSampler

W, H = 96, 72


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    root = tmp_path_factory.mktemp("corr")
    write_textured_scene(root / "s", n_frames=8, width=W, height=H, occluder=True)
    return Dataset.open(root).scenes[0]


def _exact(scene, i):
    f = scene.frames[i]
    return render(f.K, f.T_world_camera, W, H, occluder=True)


CONFIG = SamplingConfig(num_matches=400)


def _sample(scene, pairs, config=CONFIG):
    store = FrameStore([scene], None, None)
    a = store.batch([(0, i) for i, _ in pairs], torch.device("cpu"))
    b = store.batch([(0, j) for _, j in pairs], torch.device("cpu"))
    corr = sample_correspondences(
        a.depth, a.mask, a.K, a.T_world_camera, b.depth, b.mask, b.K, b.T_world_camera,
        config, torch.Generator().manual_seed(0),
    )
    return corr, a, b


PAIRS = [(0, 1), (1, 3), (2, 3), (4, 6), (5, 7), (7, 0)]


def test_matches_reproject_within_a_pixel_and_are_never_occluded(scene):
    corr, _, _ = _sample(scene, PAIRS)
    assert len(corr.matches) > 200
    occluded_candidates = 0
    for p, (i, j) in enumerate(PAIRS):
        ra, rb = _exact(scene, i), _exact(scene, j)
        fb = scene.frames[j]
        sel = corr.matches.pair == p
        uv_a = corr.matches.uv_a[sel].numpy()
        uv_b = corr.matches.uv_b[sel].numpy()
        world = ra.points[uv_a[:, 1].astype(int), uv_a[:, 0].astype(int)]
        assert (ra.hit[uv_a[:, 1].astype(int), uv_a[:, 0].astype(int)] == 1).all()
        cam_b = transform_points(invert_transform(fb.T_world_camera), world)
        proj, z = project(cam_b, fb.K)
        assert np.abs(proj - uv_b).max() <= 1.0
        col, row = np.round(uv_b).astype(int).T
        assert (rb.hit[row, col] == 1).all(), "a match landed on an occluder or background"
        assert np.abs(rb.depth[row, col] - z).max() < 0.015
        # The test has teeth: some object pixels of A are hidden in B by the occluder.
        rows, cols = np.nonzero(ra.mask)
        cam = transform_points(invert_transform(fb.T_world_camera), ra.points[rows, cols])
        pb, zb = project(cam, fb.K)
        inside = (pb[:, 0] >= 0) & (pb[:, 0] < W - 0.5) & (pb[:, 1] >= 0) & (pb[:, 1] < H - 0.5)
        pc, pr = np.round(pb[inside]).astype(int).T
        hidden = (rb.hit[pr, pc] == 2) | (rb.depth[pr, pc] < zb[inside] - 0.02)
        occluded_candidates += int(hidden.sum())
    assert occluded_candidates > 0


def test_nonmatches_lie_on_object_and_background_of_b(scene):
    config = SamplingConfig(num_matches=300, min_nonmatch_px=6.0)
    corr, _, b = _sample(scene, PAIRS, config)
    obj, bg = corr.nonmatch_object, corr.nonmatch_background
    assert len(obj) > 500 and len(bg) > 500
    col, row = obj.uv_b.long().T
    assert b.mask[obj.pair, row, col].all()
    col, row = bg.uv_b.long().T
    assert not b.mask[bg.pair, row, col].any()
    # object non-matches are far from the true match of their A pixel
    for p in range(len(PAIRS)):
        m = corr.matches.pair == p
        o = obj.pair == p
        d = torch.cdist(obj.uv_a[o], corr.matches.uv_a[m])
        true_b = corr.matches.uv_b[m][d.argmin(1)]
        assert ((obj.uv_b[o] - true_b).norm(dim=1) >= 6.0 - 1e-4).all()
    counts = corr.matches.count_per_pair(len(PAIRS))
    assert (counts <= 300).all() and (counts > 0).all()


def test_empty_mask_gives_no_correspondences(scene):
    _, a, b = _sample(scene, PAIRS[:2])
    corr = sample_correspondences(
        a.depth, torch.zeros_like(a.mask), a.K, a.T_world_camera,
        b.depth, b.mask, b.K, b.T_world_camera,
    )
    assert len(corr.matches) == len(corr.nonmatch_object) == len(corr.nonmatch_background) == 0


def test_pair_sampler_rejects_too_close_cameras(tmp_path):
    base = look_at(np.array([0.5, 0.0, 0.3]), np.zeros(3))
    near = base.copy()
    near[:3, 3] += [0.01, 0.0, 0.0]
    far = look_at(np.array([0.0, 0.5, 0.3]), np.zeros(3))
    ok = valid_pair_matrix(np.stack([base, near, far]), 0.05, 10.0)
    assert ok.tolist() == [[False, False, True], [False, False, True], [True, True, False]]

    class FakeScene:  # only the poses matter to the sampler
        def __init__(self, poses):
            self.frames = [type("F", (), {"T_world_camera": p})() for p in poses]

    sampler = PairSampler([FakeScene([base, near, far])], 0.05, 10.0)
    rng = np.random.default_rng(0)
    for _ in range(50):
        _, i, j = sampler.sample(rng)
        assert ok[i, j]
    with pytest.raises(DatasetError, match="moved"):
        PairSampler([FakeScene([base, near])], 0.05, 10.0, root=str(tmp_path))
