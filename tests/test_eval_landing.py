"""Where a click lands: outcome sorting, rates with intervals, and the command end to end."""

from __future__ import annotations

import hashlib
import json
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from cadon_viz.cli import main
from cadon_viz.data import Dataset
from cadon_viz.data.scene import ObjectInfo
from cadon_viz.eval.landing import (
    Click,
    clicks_by_source,
    landing,
    main_object,
    outcome,
    sample_clicks,
)
from cadon_viz.eval.landing_rates import (
    OUTCOMES,
    LandingResult,
    category_rate,
    paired_rate_difference,
)
from cadon_viz.model.context import ObjectContext

CAN = ObjectInfo(1, "can_00", "can")
OBJECTS = {1: CAN, 2: ObjectInfo(2, "can_01", "can"), 3: ObjectInfo(3, "book_00", "book"),
           4: ObjectInfo(4, "ball", None, distractor=True)}


def test_main_object_is_the_one_labelled_object_beside_distractors():
    def scene(*objects):
        return SimpleNamespace(meta=SimpleNamespace(objects=list(objects)))

    assert main_object(scene(OBJECTS[4], CAN)) == CAN
    assert main_object(scene(CAN, OBJECTS[3])) is None  # two labelled objects: not a source
    assert main_object(scene(OBJECTS[4], ObjectInfo(5, "thing"))) is None  # no category


@pytest.mark.parametrize(("instance", "expected"), [
    (1, "same_instance"), (2, "same_category"), (3, "other_category"), (4, "distractor"),
    (0, "background"), (9, "background")])
def test_outcome_sorts_by_the_instance_under_the_match(instance, expected):
    assert outcome(instance, OBJECTS, CAN) == expected


def test_category_rate_pools_matches_and_its_interval_holds_it():
    rate, low, high = category_rate(np.array([3, 0, 2]), np.array([4, 4, 2]))
    assert rate == pytest.approx(0.5)
    assert low <= rate <= high and low < high
    assert np.isnan(category_rate(np.zeros(2), np.zeros(2))[0])


def test_paired_difference_is_zero_for_the_same_hits_and_signed_otherwise():
    totals = np.array([4, 4, 4, 4])
    same = paired_rate_difference(totals - 1, totals - 1, totals)
    assert same == {"difference": 0.0, "low": 0.0, "high": 0.0}
    better = paired_rate_difference(totals, np.array([1, 2, 0, 1]), totals)
    assert better["difference"] == pytest.approx(0.75) and better["low"] > 0


def test_summary_shares_cover_every_scored_match():
    out = np.array([[0, 1, -1], [2, 4, 3]], dtype=np.int8)
    s = LandingResult("m", out).summary()
    assert s["matches"] == 5 and s["clicks"] == 2
    assert sum(s[k] for k in OUTCOMES) == pytest.approx(1.0)
    assert s["category"] == pytest.approx(2 / 5)


def test_a_describer_that_copies_the_truth_lands_on_the_clicked_instance(tiny_sim):
    """Descriptors one-hot in the object's name: every match lands on the clicked
    instance where the target shows it, on its category otherwise."""
    ds = Dataset.open(tiny_sim)
    clicks, targets, frames = sample_clicks(ds, frames_per_scene=2, clicks_per_frame=3)
    assert clicks and targets
    names = sorted({o.object for s in ds.scenes for o in s.meta.objects if o.object})
    owner = {}  # a frame's truth by its pixels (the describer sees only the image)
    for key, frame in frames.items():
        objects = {o.instance_id: o for o in ds.scene(key[0]).meta.objects}
        owner[hashlib.sha1(frame.rgb().tobytes()).hexdigest()] = (frame.instance_mask(), objects)
    assert len(owner) == len(frames)  # no two frames share their pixels
    cache = {}

    def describe(rgb):
        digest = hashlib.sha1(rgb.tobytes()).hexdigest()
        ids, objects = owner[digest]
        desc = np.zeros((len(names) + 1, *ids.shape), np.float32)
        desc[-1] = 1.0  # background
        for i, o in objects.items():
            if o.object in names and (ids == i).any():
                desc[names.index(o.object), ids == i] = 1.0
                desc[-1, ids == i] = 0.0
        return cache.setdefault(digest, torch.from_numpy(desc)[None])

    result = landing(describe, "truth", clicks, targets, frames)
    with_context = landing(describe, "truth+context", clicks, targets, frames,
                           context=ObjectContext(weight=2.0))
    np.testing.assert_array_equal(with_context.outcomes >= 0, result.outcomes >= 0)
    scored = result.outcomes[result.outcomes >= 0]
    assert scored.size > 0
    for i, c in enumerate(clicks):
        for j, t in enumerate(targets):
            code = result.outcomes[i, j]
            if code < 0:
                assert c.clicked.category not in t.shows
                continue
            visible = {t.objects[k].object for k in np.unique(t.instance_mask) if k in t.objects}
            if c.clicked.object in visible:
                assert OUTCOMES[code] == "same_instance"
                assert OUTCOMES[with_context.outcomes[i, j]] == "same_instance"


def test_landing_command_writes_table_json_and_plot(tiny_sim, tiny_don, tmp_path, capsys):
    out = tmp_path / "landing"
    with pytest.raises(SystemExit) as e:
        main(["eval", "landing", str(tiny_sim), "--models", str(tiny_don), "--daisy",
              "--out", str(out), "--frames-per-scene", "1", "--clicks-per-frame", "2",
              "--clutter-scales", "2", "--reference", "DAISY", "--object-context", "2"])
    assert e.value.code == 0
    data = json.loads((out / "landing.json").read_text())
    plain = {"don", "don@clutter2"}
    assert set(data["models"]) == plain | {f"{n}+context" for n in plain} | {"DAISY"}
    assert set(data["paired"]) == (
        {f"{n} - DAISY" for n in data["models"] if n != "DAISY"}
        | {"don@clutter2 - don", "don+context - don", "don@clutter2+context - don@clutter2"})
    assert (out / "landing.png").stat().st_size > 0
    assert "| DAISY |" in (out / "landing.md").read_text()
    assert (out / "command.txt").read_text().startswith("cadon-viz eval landing")


def test_a_bad_clutter_scale_is_refused_by_name(tiny_sim, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["eval", "landing", str(tiny_sim), "--daisy", "--out", str(tmp_path / "l"),
              "--clutter-scales", "0"])
    assert e.value.code != 0 and "--clutter-scales" in capsys.readouterr().out


@pytest.mark.parametrize("option, value", [("--object-context", "-1"),
                                           ("--context-radius", "0"),
                                           ("--context-radius", "0.8")])
def test_bad_object_context_settings_are_refused_by_name(tiny_sim, tmp_path, capsys,
                                                          option, value):
    with pytest.raises(SystemExit) as e:
        main(["eval", "landing", str(tiny_sim), "--daisy", "--out", str(tmp_path / "l"),
              "--object-context", "1", option, value])
    assert e.value.code != 0 and option in capsys.readouterr().out
    assert not (tmp_path / "l" / "landing.json").exists()


def test_landing_without_clutter_names_the_dataset(tmp_path, capsys):
    from cadon_viz.testing import write_sphere_scene

    write_sphere_scene(tmp_path / "ds" / "s", n_frames=2, width=32, height=24)
    with pytest.raises(SystemExit) as e:
        main(["eval", "landing", str(tmp_path / "ds"), "--daisy", "--out", str(tmp_path / "o")])
    assert e.value.code == 1
    err = capsys.readouterr()
    assert str(tmp_path / "ds") in err.out + err.err


def test_the_rate_is_the_summarys_category_rate():
    result = LandingResult("m", np.array([[0, 1, 4], [2, -1, 1], [-1, -1, -1]]))
    assert result.rate == result.summary()["category"] == pytest.approx(3 / 5)
    assert np.isnan(LandingResult("m", np.full((2, 2), -1)).rate)


def test_clicks_by_source_groups_click_indices_by_frame_in_order():
    can = ObjectInfo(1, "can_01", "can")
    clicks = [Click("a", 0, (1, 1), can), Click("b", 2, (0, 0), can),
              Click("a", 0, (3, 2), can), Click("a", 1, (2, 2), can)]
    assert clicks_by_source(clicks) == {("a", 0): [0, 2], ("b", 2): [1], ("a", 1): [3]}
    assert clicks_by_source([]) == {}
