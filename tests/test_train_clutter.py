"""Synthetic clutter pairs: pasted pixels are never matches, occluded matches are dropped,
the declared mix holds, and each variant's weight reaches the pasted-object term."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from scipy.stats import chisquare

from cadon_viz.data import Dataset
from cadon_viz.graph.store import SimilarityGraph
from cadon_viz.model.correspondences import sample_correspondences
from cadon_viz.model.loss import term_loss
from cadon_viz.model.network import NetworkConfig
from cadon_viz.model.paste import owner_at, paste_objects, placement
from cadon_viz.testing import write_two_category_spheres
from cadon_viz.train.config import ClassAwareConfig, ClutterConfig, TrainConfig
from cadon_viz.train.loop import run_training
from cadon_viz.train.variants import VariantContext, make_variant, step_random

CPU = torch.device("cpu")
BASE = TrainConfig(
    iterations=2, batch_size=2, checkpoint_every=1000, height=36, width=48, augment=False,
    network=NetworkConfig(backbone="resnet18", imagenet=False),
    class_aware=ClassAwareConfig(featuriser="raw", projection_steps=20, classes=2),
    clutter=ClutterConfig(synthetic=1.0, objects=2),
)


@pytest.fixture(scope="module")
def spheres(tmp_path_factory):
    return Dataset.open(write_two_category_spheres(tmp_path_factory.mktemp("clutter")))


def sampler_for(dataset, variant="don", config=BASE, out=None):
    return make_variant(variant, VariantContext(dataset, config, CPU, out=out))


def test_paste_puts_later_slots_on_top_and_names_their_owner():
    images = torch.zeros(1, 3, 6, 8)
    donors = torch.stack([torch.full((3, 6, 8), 0.25), torch.full((3, 6, 8), 0.75)])[None]
    masks = torch.zeros(1, 2, 6, 8, dtype=torch.bool)
    masks[0, 0, 1:4, 1:4] = True
    masks[0, 1, 2:5, 2:5] = True
    identity = torch.tensor([[1.0, 0, 0], [0, 1.0, 0]]).expand(1, 2, 2, 3)
    out, owner = paste_objects(images, donors, masks, identity)
    assert owner[0, 1, 1] == 0 and out[0, 0, 1, 1] == 0.25
    assert owner[0, 3, 3] == 1 and out[0, 0, 3, 3] == 0.75  # slot 1 over slot 0
    assert owner[0, 5, 7] == -1 and out[0, 0, 5, 7] == 0.0
    assert ((owner >= 0) == masks[0].any(0)).all()


def test_placement_puts_the_donor_beside_the_anchor():
    anchor = np.zeros((60, 80), bool)
    anchor[20:30, 30:40] = True
    donor = np.zeros((60, 80), bool)
    donor[0:10, 0:10] = True
    rng = np.random.default_rng(0)
    for _ in range(20):
        M = placement(anchor, donor, rng)
        centre = M[:, :2] @ np.array([4.5, 4.5]) + M[:, 2]
        distance = np.linalg.norm(centre - np.array([34.5, 24.5]))
        assert 0.4 * (5.6 * 2 * 0.8) - 1 < distance < 1.2 * (5.6 + 5.6 * 1.25) + 1


def test_a_pasted_objects_pixels_are_never_matches(spheres):
    sampler = sampler_for(spheres)
    seen_pasted = 0
    for step in range(8):
        sampler.sample(step, step_random(0, step, 0, CPU))
        out = sampler.last_clutter
        m = out.corr.matches
        assert len(m) > 0
        assert (owner_at(out.owner_b, m.pair, m.uv_b) == -1).all()
        o, b = out.corr.nonmatch_object, out.corr.nonmatch_background
        assert (owner_at(out.owner_b, o.pair, o.uv_b) == -1).all()
        assert (owner_at(out.owner_b, b.pair, b.uv_b) == -1).all()
        pasted = out.corr.nonmatch_pasted
        assert (owner_at(out.owner_b, pasted.pair, pasted.uv_b) >= 0).all()
        seen_pasted += len(pasted)
    assert seen_pasted > 0


def test_an_occluded_match_is_dropped(spheres):
    sampler = sampler_for(spheres)
    a = sampler.store.batch([(0, 0)], CPU)
    b = sampler.store.batch([(0, 2)], CPU)
    args = (a.depth, a.mask, a.K, a.T_world_camera)
    free = sample_correspondences(*args, b.depth, b.mask, b.K, b.T_world_camera,
                                  generator=torch.Generator().manual_seed(0))
    columns = torch.nonzero(b.mask[0])[:, 1].float()
    cut = float(columns.median())
    hidden = torch.zeros_like(b.mask)
    hidden[0, :, : int(cut)] = True  # a pasted object over the left half of B's object
    occluded = sample_correspondences(*args, b.depth, b.mask & ~hidden, b.K, b.T_world_camera,
                                      generator=torch.Generator().manual_seed(0),
                                      background_b=~b.mask & ~hidden, pasted_b=hidden,
                                      num_nonmatch_pasted=50)
    left = lambda pairs: (torch.round(pairs.uv_b[:, 0]) < int(cut)).sum()  # noqa: E731
    assert left(free.matches) > 10  # without the paste, matches land there
    assert left(occluded.matches) == 0
    assert len(occluded.matches) > 10  # the visible half keeps its matches


def test_pairs_follow_the_declared_mix(spheres):
    share, steps = 0.25, 300
    config = dataclasses.replace(BASE, batch_size=1,
                                 clutter=ClutterConfig(synthetic=share, objects=1))
    sampler = sampler_for(spheres, config=config)
    kinds = [sampler.sample(s, step_random(3, s, 0, CPU)).info["synthetic_clutter"][0]
             for s in range(steps)]
    observed = [sum(kinds), steps - sum(kinds)]
    assert chisquare(observed, [share * steps, (1 - share) * steps]).pvalue > 0.001
    # and the mix is what the test can tell apart: 0.5 would be refused
    assert chisquare(observed, [0.5 * steps, 0.5 * steps]).pvalue < 0.001


def test_synthetic_zero_draws_what_plain_don_draws(spheres):
    plain = sampler_for(spheres, config=dataclasses.replace(BASE, clutter=ClutterConfig()))
    batch = plain.sample(0, step_random(0, 0, 0, CPU))
    assert plain.last_clutter is None
    assert [t.name for t in batch.terms] == ["match", "nonmatch_object", "nonmatch_background"]


def expected_weights(sampler, out, rule):
    pasted = out.corr.nonmatch_pasted
    slot = owner_at(out.owner_b, pasted.pair, pasted.uv_b)
    donors = out.donors_b.scene[pasted.pair.numpy(), slot.numpy()]
    anchors = out.anchors
    return torch.tensor([rule(anchors[int(k)], int(d)) for k, d in
                         zip(pasted.pair, donors, strict=True)], dtype=torch.float32)


@pytest.mark.parametrize("variant", ["don", "don-gt", "don-soft", "don-soft-gt", "don-hard"])
def test_each_variants_weight_reaches_the_pasted_object_term(spheres, tmp_path, variant):
    sampler = sampler_for(spheres, variant, out=tmp_path)
    names = [s.name for s in sampler.scenes]
    category = [s.meta.objects[0].category for s in sampler.scenes]
    if variant == "don-soft":
        graph = SimilarityGraph.load(tmp_path / "graph.npz")
        node = {n: i for i, n in enumerate(graph.names)}
        rule = lambda a, d: float(graph.confidence[node[names[a]], node[names[d]]])  # noqa
    elif variant in ("don-gt", "don-soft-gt"):
        rule = lambda a, d: float(category[a] != category[d])  # noqa: E731
    elif variant == "don-hard":
        rule = lambda a, d: float(sampler.classes[a] != sampler.classes[d])  # noqa: E731
    else:
        rule = lambda a, d: 1.0  # noqa: E731
    seen = 0
    for step in range(6):
        batch = sampler.sample(step, step_random(0, step, 0, CPU))
        out = sampler.last_clutter
        term = next(t for t in batch.terms if t.name == "nonmatch_pasted")
        if variant in ("don-hard", "don-gt"):
            continue  # cross-class pairs drop their same-sequence terms; checked below
        want = expected_weights(sampler, out, rule)
        assert torch.allclose(term.weight, want)
        assert torch.allclose(out.corr.pasted_weight, want)
        seen += len(term)
    if variant in ("don-hard", "don-gt"):
        want = expected_weights(sampler, out, rule)
        assert torch.allclose(out.corr.pasted_weight, want)
        seen = len(want)
    assert seen > 0


def test_the_weight_scales_the_pasted_term_loss(spheres):
    sampler = sampler_for(spheres)
    batch = sampler.sample(0, step_random(0, 0, 0, CPU))
    term = next(t for t in batch.terms if t.name == "nonmatch_pasted")
    descriptors = torch.zeros(len(batch.images), 3, 36, 48)  # every pair is hard
    full = term_loss(descriptors, term, 0.5)
    none = term_loss(descriptors, dataclasses.replace(term, weight=torch.zeros(len(term))), 0.5)
    assert full > 0 and none == 0


def test_background_margin_reaches_the_background_term(spheres):
    config = dataclasses.replace(BASE, clutter=ClutterConfig(background_margin=2.0))
    batch = sampler_for(spheres, config=config).sample(0, step_random(0, 0, 0, CPU))
    margins = {t.name: t.margin for t in batch.terms}
    assert margins["nonmatch_background"] == 2.0 and margins["nonmatch_object"] is None


def test_soft_margin_reaches_the_c_weighted_terms_only(spheres, tmp_path):
    aware = dataclasses.replace(BASE.class_aware, soft_margin=2.0)
    config = dataclasses.replace(BASE, class_aware=aware,
                                 clutter=ClutterConfig(synthetic=1.0, background_margin=1.5))
    batch = sampler_for(spheres, "don-soft", config, out=tmp_path / "soft").sample(
        0, step_random(0, 0, 0, CPU))
    margins = {t.name: t.margin for t in batch.terms}
    assert margins == {"match": None, "nonmatch_object": None, "nonmatch_background": 1.5,
                       "nonmatch_pasted": 2.0, "nonmatch_negative": 2.0}
    plain = sampler_for(spheres, "don", config).sample(0, step_random(0, 0, 0, CPU))
    assert {t.name: t.margin for t in plain.terms}["nonmatch_pasted"] is None
    with pytest.raises(ValueError, match="soft_margin"):
        ClassAwareConfig(soft_margin=0.0)


def test_a_clutter_run_trains_and_records_its_recipe(spheres, tmp_path):
    import json

    config = dataclasses.replace(BASE, augment=True, iterations=2,
                                 clutter=ClutterConfig(synthetic=0.5, background_margin=1.0))
    result = run_training(spheres.root, tmp_path / "run", "don-soft", config, progress=False)
    assert np.isfinite(result.final_loss)
    meta = json.loads((tmp_path / "run" / "model.json").read_text())
    assert meta["train"]["clutter"]["synthetic"] == 0.5
    assert meta["train"]["clutter"]["background_margin"] == 1.0


def test_the_softmax_match_loss_reaches_the_batch_and_trains(spheres, tmp_path):
    from cadon_viz.model.loss import LossConfig

    config = dataclasses.replace(BASE, clutter=ClutterConfig(), loss=LossConfig("softmax", 0.5))
    batch = sampler_for(spheres, config=config).sample(0, step_random(0, 0, 0, CPU))
    match = next(t for t in batch.terms if t.name == "match")
    assert match.kind == "softmax" and match.temperature == 0.5
    result = run_training(spheres.root, tmp_path / "run", "don", config, progress=False)
    assert np.isfinite(result.final_loss)
