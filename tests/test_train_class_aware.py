"""The class-aware variants: their samplers yield the pairs they should, and each trains."""

from __future__ import annotations

import copy
import dataclasses
import json
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from cadon_viz.cli import main
from cadon_viz.data import Dataset
from cadon_viz.graph.store import SimilarityGraph
from cadon_viz.model.network import NetworkConfig
from cadon_viz.testing import write_two_category_spheres
from cadon_viz.train.class_aware import (
    HardSampler,
    SoftSampler,
    ground_truth_classes,
    ground_truth_negatives,
    object_pixel_pairs,
    soft_scale,
)
from cadon_viz.train.config import ClassAwareConfig, TrainConfig
from cadon_viz.train.loop import run_training
from cadon_viz.train.variants import VariantContext, make_variant, step_random

SMALL = TrainConfig(
    iterations=2, batch_size=2, checkpoint_every=1000, height=36, width=48,
    network=NetworkConfig(backbone="resnet18", imagenet=False),
    class_aware=ClassAwareConfig(featuriser="raw", projection_steps=20, classes=2),
)


@pytest.fixture(scope="module")
def spheres(tmp_path_factory):
    return Dataset.open(write_two_category_spheres(tmp_path_factory.mktemp("class_aware")))


def context(dataset, config=SMALL, out=None):
    return VariantContext(dataset, config, torch.device("cpu"), out=out)


def test_object_pixel_pairs_lie_on_both_masks():
    a = torch.zeros(2, 6, 8, dtype=torch.bool)
    b = torch.zeros(2, 6, 8, dtype=torch.bool)
    a[0, 1:3, 2:4] = True
    b[0, 4, 5] = True
    a[1, 0, 0] = True  # pair 1: B's mask is empty, so it yields nothing
    pairs = object_pixel_pairs(a, b, 50, torch.Generator().manual_seed(0))
    assert len(pairs) == 50 and (pairs.pair == 0).all()
    assert a[0, pairs.uv_a[:, 1].long(), pairs.uv_a[:, 0].long()].all()
    assert (pairs.uv_b == torch.tensor([5.0, 4.0])).all()


def test_hard_sampler_never_pairs_sequences_whose_classes_agree(spheres):
    sampler = HardSampler(context(spheres), ground_truth_classes)
    classes = {s.name: c for s, c in zip(sampler.scenes, sampler.classes, strict=True)}
    cross_seen = skipped = 0
    for step in range(40):
        batch = sampler.sample(step, step_random(0, step, 0, torch.device("cpu")))
        for (a, b), cross in zip(batch.info["frames"], batch.info["cross_class"], strict=True):
            if cross:
                assert classes[a] != classes[b]
                cross_seen += 1
            else:
                assert a == b  # same-sequence pair
        skipped += batch.info["skipped_same_class"]
        terms = {t.name: t for t in batch.terms}
        cross_idx = {i for i, c in enumerate(batch.info["cross_class"]) if c}
        assert set(terms["nonmatch_cross_class"].index_a.tolist()) <= cross_idx
        assert not set(terms["match"].index_a.tolist()) & cross_idx
    assert cross_seen > 10 and skipped > 5  # both branches ran


@pytest.mark.parametrize("negatives", ["confidence", "complement"])
def test_soft_sampler_negative_weight_enters_once(spheres, tmp_path, negatives):
    graph_cfg = dataclasses.replace(SMALL.class_aware.graph, negatives=negatives)
    config = dataclasses.replace(
        SMALL, class_aware=dataclasses.replace(SMALL.class_aware, graph=graph_cfg))
    sampler = make_variant("don-soft", context(spheres, config, out=tmp_path))
    graph = SimilarityGraph.load(tmp_path / "graph.npz")
    assert graph.config.negatives == negatives
    node = {n: i for i, n in enumerate(graph.names)}
    for step in range(10):
        batch = sampler.sample(step, step_random(0, step, 0, torch.device("cpu")))
        term = next(t for t in batch.terms if t.name == "nonmatch_negative")
        assert (term.index_b >= 2 * len(batch.info["frames"])).all()
        for k, ((a, n), w) in enumerate(zip(batch.info["frames"], batch.info["negative_weight"],
                                            strict=True)):
            assert a != n  # never a same-sequence negative
            # a confidence draw already drew in proportion to c: its weight is 1
            c = float(graph.confidence[node[a], node[n]])
            assert w == pytest.approx(1.0 if negatives == "confidence" else c)
            assert torch.allclose(term.weight[term.index_a == k], torch.tensor(w))


def test_a_graph_parameter_given_to_train_reaches_the_graph(spheres, tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", str(spheres.root), "--out", str(out), "--variant", "don-soft",
            "--iterations", "1", "--height", "36", "--width", "48", "--checkpoint-every", "5",
            "--network.backbone", "resnet18", "--network.no-imagenet", "--no-progress",
            "--class-aware.featuriser", "raw", "--class-aware.graph.lam", "0.05",
            "--class-aware.graph.n-global", "7", "--class-aware.graph.negatives", "complement"]
    with pytest.raises(SystemExit) as e:
        main(args)
    assert e.value.code == 0, capsys.readouterr().out
    graph = SimilarityGraph.load(out / "graph.npz")
    assert (graph.config.lam, graph.config.n_global, graph.config.negatives) == (
        0.05, 7, "complement")
    recorded = json.loads((out / "model.json").read_text())["train"]["class_aware"]["graph"]
    assert recorded["lam"] == 0.05 and recorded["n_global"] == 7
    assert graph.diagnostics is not None and "edge_precision" in graph.diagnostics


def test_soft_gt_negatives_are_always_another_category_with_weight_one(spheres):
    sampler = SoftSampler(context(spheres), ground_truth_negatives)
    category = {s.name: s.meta.objects[0].category for s in sampler.scenes}
    negatives = set()
    for step in range(20):
        batch = sampler.sample(step, step_random(1, step, 0, torch.device("cpu")))
        for (a, n), w in zip(batch.info["frames"], batch.info["negative_weight"], strict=True):
            assert category[a] != category[n] and w == 1.0
            negatives.add(n)
    assert len(negatives) > 1  # drawn over the other category's sequences, not one of them


def test_soft_gt_with_one_category_has_no_negative():
    scenes = [SimpleNamespace(meta=SimpleNamespace(objects=[SimpleNamespace(category="can")]),
                              path=f"s{i}") for i in range(3)]
    draw = ground_truth_negatives(scenes)
    assert draw(1, np.random.default_rng(0)) == (1, 0.0)


@pytest.mark.parametrize("variant", ["don-hard", "don-gt", "don-soft", "don-soft-gt"])
def test_each_variant_trains(spheres, tmp_path, variant):
    result = run_training(spheres.root, tmp_path / variant, variant, SMALL, progress=False)
    assert result.final_step == 2 and np.isfinite(result.final_loss)
    assert result.model_path.is_file()
    if variant in ("don-hard", "don-soft"):
        assert (tmp_path / variant / "graph.npz").is_file()


def test_soft_run_logs_the_graph_to_rerun(spheres, tmp_path):
    from rerun.chunk import RrdReader

    rrd = tmp_path / "train.rrd"
    run_training(spheres.root, tmp_path / "run", "don-soft", SMALL, rerun=rrd, progress=False)
    components: dict[str, set[str]] = {}
    for chunk in RrdReader(rrd).stream():
        components.setdefault(chunk.entity_path, set()).update(
            chunk.to_record_batch().schema.names)
    graph = " ".join(components.get("/graph", set()))
    assert "GraphNodes" in graph and "GraphEdges" in graph, components.keys()
    assert any(p.startswith("/loss") for p in components)


def test_soft_weight_scales_the_cross_sequence_term(spheres):
    config = dataclasses.replace(
        SMALL, class_aware=dataclasses.replace(SMALL.class_aware, soft_weight=0.25))
    sampler = SoftSampler(context(spheres, config), ground_truth_negatives)
    batch = sampler.sample(0, step_random(0, 0, 0, torch.device("cpu")))
    scales = {t.name: t.scale for t in batch.terms}
    assert scales["nonmatch_negative"] == 0.25 and scales["match"] == 1.0
    with pytest.raises(ValueError, match="soft_weight"):
        ClassAwareConfig(soft_weight=-1.0)


def test_soft_warmup_ramps_the_term_and_normalise_reaches_it(spheres):
    aware = dataclasses.replace(SMALL.class_aware, soft_weight=0.5, soft_warmup=4,
                                soft_normalise="all")
    sampler = SoftSampler(context(spheres, dataclasses.replace(SMALL, class_aware=aware)),
                          ground_truth_negatives)
    seen = []
    for step in (0, 1, 3, 10):
        batch = sampler.sample(step, step_random(0, step, 0, torch.device("cpu")))
        term = next(t for t in batch.terms if t.name == "nonmatch_negative")
        seen.append(term.scale)
        assert term.normalise == "all"
        assert all(t.normalise == "hard" for t in batch.terms if t is not term)
    assert seen == pytest.approx([0.125, 0.25, 0.5, 0.5])
    assert soft_scale(7, 1.0, 0) == 1.0
    with pytest.raises(ValueError, match="soft_warmup"):
        ClassAwareConfig(soft_warmup=-1)
    with pytest.raises(ValueError, match="soft_normalise"):
        ClassAwareConfig(soft_normalise="mean")  # type: ignore[arg-type]


@pytest.mark.parametrize("content", [None, b"not a zip file"])
def test_train_with_a_missing_or_corrupt_graph_is_one_error_line(spheres, tmp_path, capsys,
                                                                 content):
    graph = tmp_path / "graph.npz"
    if content is not None:
        graph.write_bytes(content)
    with pytest.raises(SystemExit) as e:
        main(["train", str(spheres.root), "--out", str(tmp_path / "run"), "--variant", "don-soft",
              "--iterations", "1", "--graph", str(graph), "--no-progress",
              "--network.backbone", "resnet18", "--network.no-imagenet"])
    assert e.value.code == 1
    out = capsys.readouterr().out
    assert f"ERROR {graph}" in out and "Traceback" not in out


def test_separate_negatives_run_the_negatives_through_their_own_forward_pass(spheres):
    from cadon_viz.train.loop import train_step

    config = dataclasses.replace(
        SMALL, class_aware=dataclasses.replace(SMALL.class_aware, separate_negatives=True))
    batch = SoftSampler(context(spheres, config), ground_truth_negatives).sample(
        0, step_random(0, 0, 0, torch.device("cpu")))
    p = SMALL.batch_size
    assert batch.groups == (2 * p, p) and len(batch.images) == 3 * p
    joint = dataclasses.replace(batch, groups=None)
    bn = torch.nn.Sequential(torch.nn.Conv2d(3, 5, 1), torch.nn.BatchNorm2d(5))

    def descriptors(b):
        torch.manual_seed(0)
        model = copy.deepcopy(bn).train()
        optimiser = torch.optim.SGD(model.parameters(), lr=0.0)
        return train_step(model, optimiser, b, 0.5)[2]

    grouped = descriptors(batch)
    expected = torch.cat([bn.train()(batch.images[: 2 * p]), bn.train()(batch.images[2 * p:])])
    torch.testing.assert_close(grouped, expected)  # per-group BatchNorm statistics
    assert not torch.allclose(grouped, descriptors(joint))


def test_a_given_graph_is_walked_with_the_runs_settings(spheres, tmp_path):
    from cadon_viz.graph.config import GraphConfig
    from cadon_viz.train.graph_setup import training_graph

    scenes = list(spheres.training_sequences())
    built = training_graph(scenes, SMALL.class_aware, None, 0, save_to=tmp_path / "g.npz")
    walk = GraphConfig(negatives="complement", walk_p=0.3, negative_power=2.0)
    config = dataclasses.replace(SMALL.class_aware, graph=walk)
    loaded = training_graph(scenes, config, tmp_path / "g.npz", 0).graph
    assert (loaded.config.negatives, loaded.config.walk_p) == ("complement", 0.3)
    np.testing.assert_array_equal(loaded.W, built.graph.W)  # the file's graph itself
    # a resumed run reuses its graph when only walk settings changed, with the new walk ...
    again = training_graph(scenes, config, None, 0, save_to=tmp_path / "g.npz")
    assert again.graph.config.negatives == "complement" and again.features is not None
    # ... and rebuilds it when a build setting changed
    other = dataclasses.replace(SMALL.class_aware, graph=GraphConfig(lam=0.01))
    rebuilt = training_graph(scenes, other, None, 0, save_to=tmp_path / "g.npz")
    assert rebuilt.graph.config.lam == 0.01
    assert SimilarityGraph.load(tmp_path / "g.npz").config.lam == 0.01


def test_a_graph_with_test_sequences_is_refused_for_training(spheres, tmp_path, capsys):
    graph = tmp_path / "g.npz"
    with pytest.raises(SystemExit) as e:
        main(["graph", str(spheres.root), "--out", str(graph), "--featuriser", "raw",
              "--quiet"])
    assert e.value.code == 0
    from cadon_viz.train.graph_setup import training_graph

    scenes = list(spheres.training_sequences())[:-1]  # one node is no training sequence now
    with pytest.raises(ValueError, match="not training sequences"):
        training_graph(scenes, SMALL.class_aware, graph, 0)


def test_don_hard_on_a_given_graph_trains_its_projection_on_the_frame_features(spheres,
                                                                               tmp_path):
    """A loaded graph brings its frame features back (its own featuriser), so DON+Hard's
    classes come from what a graph built in the run would give them, not from its five local
    centroids per sequence; frames the graph was not built from fall back to the centroids."""
    from cadon_viz.train.graph_setup import training_graph

    scenes = list(spheres.training_sequences())
    built = training_graph(scenes, SMALL.class_aware, None, 0, save_to=tmp_path / "g.npz")
    plain = training_graph(scenes, SMALL.class_aware, tmp_path / "g.npz", 0)
    assert plain.features is None  # DON+Soft needs none: nothing is featurised
    loaded = training_graph(scenes, SMALL.class_aware, tmp_path / "g.npz", 0, features=True)
    np.testing.assert_array_equal(loaded.features.features, built.features.features)
    np.testing.assert_array_equal(loaded.features.sequence, built.features.sequence)
    fewer = dataclasses.replace(SMALL.class_aware, max_frames=2)
    assert training_graph(scenes, fewer, tmp_path / "g.npz", 0, features=True).features is None


def test_the_progress_bars_match_count_is_the_losss_for_the_class_aware_samplers(spheres):
    from cadon_viz.train.loop import _match_count

    for sampler in (SoftSampler(context(spheres), ground_truth_negatives),
                    HardSampler(context(spheres), ground_truth_classes)):
        batch = sampler.sample(0, step_random(0, 0, 0, torch.device("cpu")))
        matches = [t for t in batch.terms if t.kind == "match"]
        assert matches and _match_count(batch) == sum(len(t) for t in matches) > 0
