"""Multi-object training scenes and within-scene pairs (``--clutter.multi-object``): the
generated scenes hold training instances only and are never evaluated, every match lies on
object pixels and reprojects, the declared mix of data types holds, and the option is
recorded and compared on resume."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch
from scene_support import (
    assert_never_evaluated,
    assert_others_unchanged,
    generated_with_and_without,
)
from scipy.stats import chisquare

from cadon_viz.data import DatasetError
from cadon_viz.errors import OptionError
from cadon_viz.geometry import backproject, invert_transform, project, transform_points
from cadon_viz.model.checkpoint import CheckpointError
from cadon_viz.model.network import NetworkConfig
from cadon_viz.sim import presets
from cadon_viz.train.config import ClassAwareConfig, ClutterConfig, TrainConfig
from cadon_viz.train.loop import run_training
from cadon_viz.train.multi_object import conditional_synthetic, data_type_shares
from cadon_viz.train.variants import VariantContext, make_variant, step_random

CPU = torch.device("cpu")
# tiny, with one held-out instance per category (can_02, mug_02) and their test sequences
HELD = presets.Preset("tiny-held", categories=("can", "mug"), per_category=2, sequences=2,
                      frames=3, test_sequences=2, held_out=1, clutter_scenes=1,
                      clutter_frames=3, clutter_objects=2, clutter_distractors=1,
                      width=64, height=48)
BASE = TrainConfig(
    iterations=2, batch_size=1, checkpoint_every=1000, augment=False,
    network=NetworkConfig(backbone="resnet18", imagenet=False),
    class_aware=ClassAwareConfig(featuriser="raw", projection_steps=20, classes=2),
    clutter=ClutterConfig(multi_object=1.0),
)


@pytest.fixture(scope="module")
def held(tmp_path_factory):
    """``(with, without)``: the preset with two multi-object training scenes, and without."""
    return generated_with_and_without(tmp_path_factory.mktemp("multi"), HELD,
                                      "--train-clutter-scenes", 2)


def sampler_for(dataset, variant="don", config=BASE, out=None):
    return make_variant(variant, VariantContext(dataset, config, CPU, out=out))


def test_training_scenes_hold_training_instances_only(held):
    ds, _ = held
    trained = {o.object for s in ds.training_sequences() for o in s.meta.objects}
    held_out = {o.object for s in ds.by_kind("single_object") if s.meta.split == "test"
                for o in s.meta.objects}
    assert trained == {"can_01", "mug_01"} and held_out == {"can_02", "mug_02"}
    scenes = ds.training_clutter()
    assert [s.name for s in scenes] == ["train_clutter_000", "train_clutter_001"]
    tests = ds.evaluation_clutter()
    assert [s.name for s in tests] == ["clutter_000"]
    layouts = [[o["T_world_object"] for o in s.meta.ground_truth["objects"].values()]
               for s in tests]
    for scene in scenes:
        assert scene.meta.kind == "multi_object" and scene.meta.split == "train"
        names = {o.object for o in scene.meta.objects}
        assert len(names) >= 2 and names <= trained and not any(o.distractor for o in
                                                               scene.meta.objects)
        poses = [o["T_world_object"] for o in scene.meta.ground_truth["objects"].values()]
        assert poses not in layouts  # not a test scene's layout
        for frame in scene.frames:
            ids = frame.instance_mask()
            assert set(np.unique(ids)) - {0} <= {o.instance_id for o in scene.meta.objects}
            assert (ids > 0).sum() > 20


def test_the_option_leaves_every_other_scene_as_it_was(held):
    ds, plain = held
    assert_others_unchanged(ds, plain, "train_clutter")


def test_benchmark_landing_and_single_object_samplers_leave_them_out(held):
    ds, _ = held
    assert_never_evaluated(ds, "train_clutter")
    plain = sampler_for(ds, config=dataclasses.replace(BASE, clutter=ClutterConfig()))
    assert [s.name for s in plain.scenes] == ["seq_000_can_01", "seq_001_mug_01"]
    assert [s.name for s in sampler_for(ds).scenes] == [s.name for s in plain.scenes]


SAMPLING = BASE.sampling


def world_points(frame, uv: np.ndarray) -> np.ndarray:
    col, row = np.round(uv).astype(int).T
    z = frame.depth()[row, col]
    return transform_points(frame.T_world_camera, backproject(uv, z, np.asarray(frame.K)))


def test_every_match_is_on_object_pixels_and_reprojects(held):
    ds, _ = held
    sampler = sampler_for(ds, config=dataclasses.replace(BASE, batch_size=2))
    checked = 0
    for step in range(6):
        batch = sampler.sample(step, step_random(0, step, 0, CPU))
        assert batch.info["data_type"] == "multi_object"
        assert [t.name for t in batch.terms] == ["match", "nonmatch_object",
                                                 "nonmatch_background"]
        out = sampler.last_multi_object
        for k, (name, ia, ib) in enumerate(out.frames):
            a, b = ds.scene(name).frame(ia), ds.scene(name).frame(ib)
            m = out.corr.matches.select(out.corr.matches.pair == k)
            uv_a, uv_b = m.uv_a.numpy(), m.uv_b.numpy()
            ids_a, ids_b = a.instance_mask(), b.instance_mask()
            col_a, row_a = np.round(uv_a).astype(int).T
            col_b, row_b = np.round(uv_b).astype(int).T
            on_a, on_b = ids_a[row_a, col_a], ids_b[row_b, col_b]
            assert (on_a > 0).all() and (on_b > 0).all()
            assert (on_a == on_b).mean() > 0.99  # the same object, but at its very edge
            # A's surface point seen from B: at uv_b, and B's depth there agrees (not hidden)
            in_b = transform_points(invert_transform(b.T_world_camera), world_points(a, uv_a))
            uv, z = project(in_b, np.asarray(b.K))
            assert np.abs(uv - uv_b).max() < 0.01
            observed = b.depth()[row_b, col_b]
            tol = SAMPLING.depth_abs_tol + SAMPLING.depth_rel_tol * z
            assert (np.abs(observed - z) <= tol + 1e-6).all()
            o = out.corr.nonmatch_object.select(out.corr.nonmatch_object.pair == k)
            g = out.corr.nonmatch_background.select(out.corr.nonmatch_background.pair == k)
            col_o, row_o = np.round(o.uv_b.numpy()).astype(int).T
            col_g, row_g = np.round(g.uv_b.numpy()).astype(int).T
            assert (ids_b[row_o, col_o] > 0).all() and (ids_b[row_g, col_g] == 0).all()
            checked += len(m)
    assert checked > 1000


def test_data_types_follow_their_declared_mix(held):
    ds, _ = held
    clutter = ClutterConfig(synthetic=0.25, multi_object=0.25, objects=1)
    assert conditional_synthetic(clutter) == pytest.approx(1 / 3)
    shares = data_type_shares(clutter)
    config = dataclasses.replace(BASE, clutter=clutter)
    sampler, steps = sampler_for(ds, config=config), 240
    counts = dict.fromkeys(shares, 0)
    for s in range(steps):
        info = sampler.sample(s, step_random(5, s, 0, CPU)).info
        kind = ("multi_object" if info["data_type"] == "multi_object" else
                "synthetic" if info["synthetic_clutter"][0] else "single_object")
        counts[kind] += 1
    observed = [counts[k] for k in shares]
    assert chisquare(observed, [shares[k] * steps for k in shares]).pvalue > 0.001
    # and the test can tell the mix apart: a third each would be refused
    assert chisquare(observed, [steps / 3] * 3).pvalue < 0.001


@pytest.mark.parametrize("variant", ["don-soft", "don-gt"])
def test_a_class_aware_variant_keeps_its_terms_and_takes_dons_on_multi_object_steps(
        held, tmp_path, variant):
    ds, _ = held
    config = dataclasses.replace(BASE, clutter=ClutterConfig(multi_object=0.5))
    sampler = sampler_for(ds, variant, config, out=tmp_path)
    kinds = set()
    for step in range(12):
        batch = sampler.sample(step, step_random(0, step, 0, CPU))
        names = [t.name for t in batch.terms]
        kinds.add(batch.info["data_type"])
        if batch.info["data_type"] == "multi_object":
            assert names == ["match", "nonmatch_object", "nonmatch_background"]
            assert len(batch.images) == 2
        else:
            own = "nonmatch_negative" if variant == "don-soft" else "nonmatch_cross_class"
            assert own in names
    assert kinds == {"multi_object", "variant"}


def test_the_option_is_recorded_and_a_resume_with_another_value_is_refused(held, tmp_path):
    ds, _ = held
    config = dataclasses.replace(BASE, clutter=ClutterConfig(multi_object=0.5),
                                 checkpoint_every=1)
    result = run_training(ds.root, tmp_path / "run", "don", config, progress=False)
    assert np.isfinite(result.final_loss)
    meta = json.loads((tmp_path / "run" / "model.json").read_text())
    assert meta["train"]["clutter"]["multi_object"] == 0.5
    changed = dataclasses.replace(config, iterations=4,
                                  clutter=ClutterConfig(multi_object=0.25))
    with pytest.raises(CheckpointError, match=r"clutter\.multi_object: 0\.5 -> 0\.25"):
        run_training(ds.root, tmp_path / "run", "don", changed, progress=False)


def test_bad_shares_and_missing_scenes_are_refused(held):
    with pytest.raises(OptionError, match="--clutter.multi-object"):
        ClutterConfig(multi_object=1.5)
    with pytest.raises(OptionError, match="sum to at most 1"):
        ClutterConfig(synthetic=0.6, multi_object=0.5)
    _, plain = held
    with pytest.raises(DatasetError, match="--train-clutter-scenes"):
        sampler_for(plain)


def test_any_valid_pair_of_shares_builds_a_sampler(held):
    """The variant's own steps draw synthetic pairs at S / (1 - P): a share above
    (1 - P)^2 once failed the sum check of the rebuilt config."""
    ds, _ = held
    for synthetic, multi in ((0.4, 0.5), (0.0, 1.0), (0.9, 0.1)):
        config = dataclasses.replace(
            BASE, clutter=ClutterConfig(synthetic=synthetic, multi_object=multi))
        assert sampler_for(ds, config=config).share == multi


def test_the_command_lines_take_the_options(capsys, tmp_path):
    from bad_input_support import error_line, run_cli

    code, text = run_cli(capsys, "generate", "--out", tmp_path / "g",
                         "--train-clutter-scenes", "-1")
    assert code == 1 and "--train-clutter-scenes: must be at least 0, got -1" in error_line(text)
    code, text = run_cli(capsys, "train", tmp_path / "none", "--out", tmp_path / "run",
                         "--clutter.multi-object", "0.8", "--clutter.synthetic", "0.5")
    assert code == 2 and "sum to at most 1" in " ".join(text.split())  # as tyro words it


def test_a_split_on_held_out_sequences_alone_keeps_every_clutter_scene_evaluated(tmp_path):
    """Only a test mark on a multi-object scene makes the unmarked ones training scenes."""
    import numpy as np

    from cadon_viz.data import Dataset, SceneMeta, SceneWriter

    def scene(name: str, kind: str, split: str) -> None:
        K = np.array([[50.0, 0, 32], [0, 50.0, 24], [0, 0, 1]])
        SceneWriter(tmp_path / name, K, 64, 48, SceneMeta(kind=kind, split=split))

    scene("held_out", "single_object", "test")
    scene("clutter_a", "multi_object", "train")
    scene("clutter_b", "multi_object", "train")
    dataset = Dataset.open(tmp_path)
    assert [s.name for s in dataset.evaluation_clutter()] == ["clutter_a", "clutter_b"]
    assert dataset.training_clutter() == []


def test_the_labelling_tool_never_offers_a_training_clutter_scene(held):
    from cadon_viz.label.progress import offered_scenes

    dataset, _ = held
    offered = {s.name for s in offered_scenes(dataset, "multi_object")}
    training = {s.name for s in dataset.training_clutter()}
    assert training and offered and not offered & training
