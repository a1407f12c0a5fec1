"""The landing diagnosis split by clicked instance, by area, and by search region."""

from __future__ import annotations

import hashlib
import json
import shutil

import numpy as np
import pytest
import torch

from cadon_viz.cli import main
from cadon_viz.data import Dataset
from cadon_viz.data.scene import ObjectInfo
from cadon_viz.eval.landing import Click, Target, landing, nearest_pixel, sample_clicks
from cadon_viz.eval.landing_rates import OUTCOMES, LandingResult
from cadon_viz.eval.landing_split import (
    SPLITS,
    category_areas,
    category_splits,
    held_out_instances,
    landing_splits,
    main_rows,
    split_table,
    tercile_bins,
    training_objects,
)

CAN = ObjectInfo(1, "can_00", "can")
OBJECTS = {1: CAN, 2: ObjectInfo(2, "can_01", "can"), 3: ObjectInfo(3, "book_00", "book"),
           4: ObjectInfo(4, "ball", None, distractor=True)}


@pytest.fixture(scope="module")
def held_out_sim(tiny_sim, tmp_path_factory):
    """The tiny dataset with its can sequence held out (split: test): can_01 is a held-out
    instance, mug_01 a training one."""
    root = tmp_path_factory.mktemp("split") / "tiny"
    shutil.copytree(tiny_sim, root)
    meta = next(root.glob("seq_*_can_*")) / "scene.yaml"
    meta.write_text(meta.read_text().replace("kind: single_object", "kind: single_object\n"
                                             "split: test", 1))
    return Dataset.open(root)


def test_category_area_sums_the_category_and_ignores_distractors():
    mask = np.zeros((4, 5), np.int32)
    mask[0, :3], mask[1, :2], mask[2, :4], mask[3, :] = 1, 2, 3, 4
    target = Target.of("clutter", 0, mask, OBJECTS)
    clicks = [Click("s", 0, (0, 0), CAN), Click("s", 0, (0, 0), OBJECTS[3]),
              Click("s", 0, (0, 0), ObjectInfo(1, "mug_00", "mug"))]
    assert category_areas(clicks, [target]).tolist() == [[5], [4], [0]]


def test_tercile_bins_cover_every_match_once_with_edges_from_the_scored_ones():
    areas = np.array([[10, 20, 30], [40, 50, 60], [70, 80, 900]])
    scored = np.ones_like(areas, dtype=bool)
    scored[2, 2] = False  # the edges come from the other eight
    (low, high), bins = tercile_bins(areas, scored)
    assert (low, high) == pytest.approx(tuple(np.quantile(areas.ravel()[:8], [1 / 3, 2 / 3])))
    together = sum(b.astype(int) for b in bins.values())
    assert (together == 1).all() and bins["area_large"][2, 2]
    (low, _), empty = tercile_bins(areas, np.zeros_like(scored))
    assert np.isnan(low) and not any(b.any() for b in empty.values())


def test_subset_keeps_rows_and_unscores_pairs_outside():
    out = np.array([[0, 4, -1], [2, 1, 3]], dtype=np.int8)
    r = LandingResult("m", out, np.array([[0, 1, -1], [2, 1, 3]], dtype=np.int8))
    assert r.subset(np.array([False, True])).outcomes.tolist() == [[2, 1, 3]]
    pairs = np.array([[True, False, True], [True, True, False]])
    assert r.subset(np.array([True, True]), pairs).outcomes.tolist() == [[0, -1, -1],
                                                                         [2, 1, -1]]
    assert r.subset(np.array([True, False]), masked=True).outcomes.tolist() == [[0, 1, -1]]
    with pytest.raises(ValueError):
        LandingResult("m", out).subset(np.array([True, True]), masked=True)


def test_nearest_pixel_is_best_match_and_keeps_to_its_region():
    from cadon_viz.model.query import best_match, squared_distance_image

    rng = np.random.default_rng(0)
    target, query = torch.from_numpy(rng.normal(size=(4, 6, 7)).astype(np.float32)), \
        torch.zeros(4)
    squared = squared_distance_image(query, target)
    assert nearest_pixel(squared) == best_match(query, target)[0]
    region = np.zeros((6, 7), bool)
    region[4, 5] = True
    assert nearest_pixel(squared, region) == (5, 4)
    assert nearest_pixel(squared, np.zeros((6, 7), bool)) is None


def test_training_clicks_come_after_the_held_out_ones_and_leave_them_unchanged(held_out_sim):
    plain, targets, _ = sample_clicks(held_out_sim, 2, 3, seed=0)
    both, targets_b, frames = sample_clicks(held_out_sim, 2, 3, seed=0, training_sequences=None)
    assert both[:len(plain)] == plain and not any(c.training for c in plain)
    extra = both[len(plain):]
    assert extra and all(c.training and c.clicked.object == "mug_01" for c in extra)
    assert [(t.scene, t.frame) for t in targets] == [(t.scene, t.frame) for t in targets_b]
    assert all((c.scene, c.frame) in frames for c in both)
    assert training_objects(held_out_sim) == {"mug_01"}
    held = held_out_instances(both, training_objects(held_out_sim))
    assert held.tolist() == [c.clicked.object == "can_01" for c in both]


def _describers(frames, dataset, by_category: bool):
    """A truth describer (one-hot in the category under the pixel, else background) or a
    constant one; the truth is found by the frame's pixels."""
    cats = sorted({o.category for s in dataset.scenes for o in s.meta.objects if o.category})
    owner = {hashlib.sha1(f.rgb().tobytes()).hexdigest():
             (f.instance_mask(), {o.instance_id: o for o in dataset.scene(k[0]).meta.objects})
             for k, f in frames.items()}

    def describe(rgb):
        ids, objects = owner[hashlib.sha1(rgb.tobytes()).hexdigest()]
        desc = np.zeros((len(cats) + 1, *ids.shape), np.float32)
        if by_category:
            desc[-1] = 1.0
            for i, o in objects.items():
                if o.category in cats and not o.distractor:
                    desc[cats.index(o.category), ids == i], desc[-1, ids == i] = 1.0, 0.0
        return torch.from_numpy(desc)[None]

    return describe


def test_splits_of_a_truth_and_a_constant_model(held_out_sim):
    clicks, targets, frames = sample_clicks(held_out_sim, 2, 3, seed=0, training_sequences=1)
    results = [landing(_describers(frames, held_out_sim, by), name, clicks, targets, frames)
               for name, by in (("truth", True), ("constant", False))]
    data = landing_splits(results, clicks, targets, training_objects(held_out_sim), "truth")
    splits = data["splits"]
    held_cats = sorted({c.clicked.category for c in clicks if not c.training})
    by_category = {f"category_{c}" for c in held_cats}
    assert set(splits) == set(SPLITS) | by_category
    held, trained = splits["held_out_instance"], splits["training_instance"]
    assert held["clicks"] + trained["clicks"] == len(clicks) and min(
        held["clicks"], trained["clicks"]) > 0
    for key in ("held_out_instance", "training_instance", "object_pixels"):
        assert splits[key]["models"]["truth"]["category"] == 1.0
    masked = splits["object_pixels"]["models"]["constant"]
    assert masked["background"] == 0.0 and masked["matches"] > 0  # never off the objects
    corner_empty = all(t.instance_mask[0, 0] == 0 for t in targets)
    if corner_empty:  # ties go to the first pixel: the constant model lands on background
        assert splits["held_out_instance"]["models"]["constant"]["background"] == 1.0
    diff = splits["held_out_instance"]["paired"]["constant - truth"]
    assert diff["difference"] <= diff["high"] and diff["difference"] < 0
    areas = [splits[k]["models"]["truth"]["matches"] for k in SPLITS if k.startswith("area")]
    summaries, _ = main_rows(results, clicks, "truth")
    assert sum(areas) == summaries["truth"]["matches"]  # the bins split the held-out matches
    assert summaries["truth"]["clicks"] == data["clicks"]["held_out_sequences"]
    rows = [splits[k]["models"]["constant"] for k in sorted(by_category)]
    assert sum(r["clicks"] for r in rows) == summaries["constant"]["clicks"]
    assert sum(r["matches"] for r in rows) == summaries["constant"]["matches"]
    for name in held_cats:  # each row holds its category's held-out clicks, and only those
        kept = [c for c in clicks if not c.training and c.clicked.category == name]
        assert splits[f"category_{name}"]["clicks"] == len(kept)
    text = split_table(data)
    assert f"| clicked category: {held_cats[0]} | truth |" in text
    assert "| clicked instance held out of training | truth |" in text
    assert "| search over object pixels only | constant - truth |" in text
    assert sum(splits["object_pixels"]["models"]["truth"][k] for k in OUTCOMES) == \
        pytest.approx(1.0)


def test_landing_command_writes_the_splits_beside_the_unchanged_rows(held_out_sim, tmp_path):
    out = tmp_path / "landing"
    args = ["eval", "landing", str(held_out_sim.root), "--daisy", "--reference", "DAISY",
            "--frames-per-scene", "1", "--clicks-per-frame", "2"]
    for extra, folder in ((["--training-sequences", "0"], out / "none"), ([], out / "with")):
        with pytest.raises(SystemExit) as e:
            main([*args, *extra, "--out", str(folder)])
        assert e.value.code == 0
    none, with_ = (json.loads((out / f / "landing.json").read_text()) for f in ("none", "with"))
    assert none["models"] == with_["models"]  # the held-out figures stay as they were
    assert with_["clicks"]["training_sequences"] > 0 == none["clicks"]["training_sequences"]
    assert set(SPLITS) <= set(with_["splits"]) and len(with_["area_terciles_px"]) == 2
    assert any(k.startswith("category_") for k in with_["splits"])
    assert "**Splits**" in (out / "with" / "landing.md").read_text()


def test_each_clicked_category_is_scored_on_its_held_out_clicks_alone():
    book = OBJECTS[3]
    clicks = [Click("s", 0, (0, 0), CAN), Click("s", 1, (0, 0), CAN),
              Click("t", 0, (0, 0), book), Click("u", 0, (0, 0), book, training=True)]
    # outcome codes per click and target: the cans land on their category, the book on the
    # background once of twice, the training click (left out) on the other category
    codes = np.array([[0, 1], [1, -1], [4, 0], [2, 2]])
    rows = category_splits([LandingResult("m", codes), LandingResult("r", np.zeros_like(codes))],
                           clicks, "r")
    assert set(rows) == {"category_can", "category_book"}
    can, book_row = rows["category_can"], rows["category_book"]
    assert (can["clicks"], can["models"]["m"]["matches"], can["models"]["m"]["category"]) == (
        2, 3, 1.0)
    assert (book_row["clicks"], book_row["models"]["m"]["category"]) == (1, 0.5)
    assert book_row["models"]["m"]["background"] == 0.5
    assert book_row["paired"]["m - r"]["difference"] == pytest.approx(-0.5)
