"""``cadon-viz generate --distractor-sequences N``: training sequences of the clutter objects
alone, marked distractors, used by training and the graph and never by the benchmark or the
clicks, with every other scene left as it was."""

from __future__ import annotations

import numpy as np
import pytest
from scene_support import (
    assert_never_evaluated,
    assert_others_unchanged,
    generated_with_and_without,
)

from cadon_viz.graph.features import training_sequences
from cadon_viz.sim import presets

# tiny with a held-out instance per category; its distractors are pybullet_data's URDFs
HELD = presets.Preset("tiny-distractors", categories=("can", "mug"), per_category=2,
                      sequences=2, frames=3, test_sequences=2, held_out=1, clutter_scenes=1,
                      clutter_frames=3, clutter_objects=2, clutter_distractors=1,
                      width=64, height=48)


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """``(with, without)``: the preset with three distractor sequences, and without."""
    return generated_with_and_without(tmp_path_factory.mktemp("distractors"), HELD,
                                      "--distractor-sequences", 3)


def test_the_sequences_show_one_distractor_each_in_training(made):
    ds, _ = made
    added = [s for s in ds if s.name.startswith("seq_distractor_")]
    assert [s.name for s in added] == ["seq_distractor_000_duck", "seq_distractor_001_teddy",
                                       "seq_distractor_002_lego"]
    for scene in added:
        assert scene.meta.kind == "single_object" and scene.meta.split == "train"
        (obj,) = scene.meta.objects
        assert obj.distractor and obj.category is None
        assert scene.name.endswith(obj.object)
        assert len(scene) == HELD.frames
        for frame in scene.frames:  # the object is in view and its mask is its own
            ids = frame.instance_mask()
            assert set(np.unique(ids)) <= {0, obj.instance_id}
            assert (ids == obj.instance_id).sum() > 20
    trained = [s.name for s in ds.training_sequences()]
    assert trained[-3:] == [s.name for s in added]
    assert [s.name for s in training_sequences(ds.scenes)][-3:] == [s.name for s in added]


def test_every_other_scene_is_left_as_it_was(made):
    ds, plain = made
    assert_others_unchanged(ds, plain, "seq_distractor_")


def test_no_benchmark_pair_or_click_starts_on_them(made):
    assert_never_evaluated(made[0], "seq_distractor_", training_sequences=3)


def test_a_set_without_distractors_is_refused(tmp_path):
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(presets.PRESETS, HELD.name, HELD)
        mp.setattr(presets.objects, "pybullet_distractors", lambda: ())
        with pytest.raises(ValueError, match="needs distractors"):
            presets.generate_dataset(tmp_path / "d", preset=HELD.name, workers=0,
                                     progress=False, distractor_sequences=1)
    with pytest.raises(ValueError, match="--distractor-sequences"):
        presets.generate_dataset(tmp_path / "e", preset="tiny", distractor_sequences=-1)


def test_the_ground_truth_variants_take_each_distractor_as_a_class_of_its_own(made):
    from cadon_viz.train.class_aware import ground_truth_classes

    ds, _ = made
    scenes = ds.training_sequences()
    classes = ground_truth_classes(scenes).classes
    names = [s.meta.objects[0].category or s.meta.objects[0].object for s in scenes]
    assert names == ["can", "mug", "duck", "teddy", "lego"]
    assert len(set(classes.tolist())) == 5  # two categories, three distractors


def test_classify_says_a_distractor_sequence_has_no_category(made):
    from cadon_viz.eval.classify import held_out_split

    ds, plain = made
    with pytest.raises(ValueError, match="seq_distractor_000_duck.*no category"):
        held_out_split(ds)
    with pytest.raises(ValueError, match="no object instance has two sequences"):
        held_out_split(plain)  # the same set without them gets past the labels
