"""keypoints.json: schema errors, round trip, COCO export, evaluation pairs, CDF maths."""

import copy
import json

import numpy as np
import pytest

from cadon_viz.data import DatasetError
from cadon_viz.data.keypoints import load_keypoints, parse_keypoints, save_keypoints, to_coco
from cadon_viz.eval.metrics import area_under_cdf, cdf, summarise
from cadon_viz.eval.pairs import evaluation_pairs, pair_error

HAND_WRITTEN = {
    "schema_version": 1,
    "categories": [
        {"id": 1, "name": "can", "keypoints": ["top", "bottom"], "skeleton": [["top", "bottom"]]},
        {"id": 2, "name": "book", "keypoints": ["corner", "spine"]},
    ],
    "images": [
        {"id": 10, "scene": "can_a", "frame": 0, "file": "can_a/processed/images/000000_rgb.png",
         "width": 100, "height": 80, "kind": "single_object"},
        {"id": 11, "scene": "can_a", "frame": 5, "file": "can_a/processed/images/000005_rgb.png",
         "width": 100, "height": 80, "kind": "single_object"},
        {"id": 12, "scene": "can_b", "frame": 2, "file": "can_b/processed/images/000002_rgb.png",
         "width": 100, "height": 80, "kind": "single_object"},
        {"id": 20, "scene": "clutter", "frame": 3,
         "file": "clutter/processed/images/000003_rgb.png",
         "width": 100, "height": 80, "kind": "multi_object"},
    ],
    "instances": [
        {"id": 1, "image": 10, "category": 1, "object_id": 1, "object": "can_0"},
        {"id": 2, "image": 11, "category": 1, "object_id": 1, "object": "can_0"},
        {"id": 3, "image": 12, "category": 1, "object_id": 1, "object": "can_1"},
        {"id": 4, "image": 20, "category": 1, "object_id": 1, "object": "can_2"},
        {"id": 5, "image": 20, "category": 1, "object_id": 2, "object": "can_3"},
        {"id": 6, "image": 20, "category": 2, "object_id": 3, "object": "book_0"},
    ],
    "keypoints": [
        {"instance": 1, "name": "top", "u": 10.0, "v": 20.0, "visibility": 2},
        {"instance": 1, "name": "bottom", "u": 10.0, "v": 60.0, "visibility": 1},
        {"instance": 2, "name": "top", "u": 30.0, "v": 20.0, "visibility": 2},
        {"instance": 3, "name": "top", "u": 50, "v": 25, "visibility": 2},
        {"instance": 4, "name": "top", "u": 5.0, "v": 5.0, "visibility": 2},
        {"instance": 5, "name": "top", "u": 90.0, "v": 70.0, "visibility": 2},
        {"instance": 5, "name": "bottom", "u": 90.0, "v": 79.4, "visibility": 2},
        {"instance": 6, "name": "corner", "u": 0.0, "v": 0.0, "visibility": 2},
    ],
    "provenance": {"annotator": "test", "time": "2026-12-14T00:00:00Z"},
}


def errors_of(mutate):
    data = copy.deepcopy(HAND_WRITTEN)
    mutate(data)
    with pytest.raises(DatasetError) as info:
        parse_keypoints(data, "bench/keypoints.json")
    assert str(info.value).startswith("bench/keypoints.json: ")
    return str(info.value)


def test_hand_written_file_loads_and_round_trips(tmp_path):
    content = parse_keypoints(HAND_WRITTEN)
    assert [c.name for c in content.categories] == ["can", "book"]
    assert content.category("can").skeleton == (("top", "bottom"),)
    path = tmp_path / "keypoints.json"
    save_keypoints(path, content)
    assert load_keypoints(path) == content


@pytest.mark.parametrize(
    ("mutate", "words"),
    [
        (lambda d: d["instances"][0].update(category=9), "unknown category 9"),
        (lambda d: d["keypoints"][0].update(name="rim"), "keypoint name not in the schema"),
        (lambda d: d["keypoints"][0].update(u=99.5), "outside the 100x80 image"),
        (lambda d: d["keypoints"][0].update(v=-0.6), "outside"),
        (lambda d: d["images"].append(dict(d["images"][0])), "images id 10: duplicate id"),
        (lambda d: d["instances"].append(dict(d["instances"][0])), "duplicate id"),
        (lambda d: d["categories"][1].update(id=1), "categories id 1: duplicate id"),
        (lambda d: d["keypoints"].append(dict(d["keypoints"][0])), "duplicate keypoint"),
        (lambda d: d["keypoints"][0].update(visibility=3), "visibility must be 0, 1 or 2"),
        (lambda d: d["keypoints"][0].update(instance=77), "unknown instance 77"),
        (lambda d: d["instances"][0].update(image=99), "unknown image 99"),
        (lambda d: d["keypoints"][0].pop("u"), "missing field 'u'"),
        (lambda d: d["keypoints"][0].update(u="12"), "'u' must be float"),
        (lambda d: d["categories"][0].update(skeleton=[["top", "x"]]), "skeleton edge"),
        (lambda d: d.pop("images"), "images: missing or not a list"),
        (lambda d: d.update(schema_version=7), "schema_version must be 1"),
        (lambda d: d["images"][0].update(kind="many"), "kind must be"),
        (lambda d: d.update(provenance="me"), "provenance"),
    ],
)
def test_every_schema_error_is_named(mutate, words):
    assert words in errors_of(mutate)


def test_unlabelled_keypoints_may_lie_anywhere():
    data = copy.deepcopy(HAND_WRITTEN)
    data["keypoints"][0].update(u=-1.0, visibility=0)
    parse_keypoints(data)


def test_all_errors_reported_together():
    def two(d):
        d["keypoints"][0].update(name="rim")
        d["instances"][1].update(category=5)

    message = errors_of(two)
    assert "keypoint name not in the schema" in message and "unknown category 5" in message


def test_bad_json_names_the_file(tmp_path):
    path = tmp_path / "k.json"
    path.write_text('{"schema_version": 1,')
    with pytest.raises(DatasetError, match=r"k\.json: not valid JSON \(line 1"):
        load_keypoints(path)
    with pytest.raises(DatasetError, match="missing"):
        load_keypoints(tmp_path / "none.json")


def test_coco_export_shifts_to_corner_origin():
    coco = to_coco(parse_keypoints(HAND_WRITTEN))
    assert coco["categories"][0]["skeleton"] == [[1, 2]]
    ann = next(a for a in coco["annotations"] if a["id"] == 1)
    assert ann["keypoints"] == [10.5, 20.5, 2, 10.5, 60.5, 1]
    assert ann["num_keypoints"] == 2 and ann["bbox"] == [10.5, 20.5, 0.0, 40.0]
    json.dumps(coco)  # serialisable


def test_pairs_from_hand_written_file():
    content = parse_keypoints(HAND_WRITTEN)
    multi = evaluation_pairs(content, "multi_object")
    # queries: visible single-object keypoints (instances 1, 2, 3: "top"); each -> clutter
    assert len(multi) == 3
    assert all(p.target_image == 20 and p.keypoint == "top" for p in multi)
    np.testing.assert_array_equal(multi[0].target_uv, [[5.0, 5.0], [90.0, 70.0]])
    single = evaluation_pairs(content, "single_object")
    # never within a sequence: can_a frames pair with can_b and back, not with each other
    assert sorted((p.query_image, p.target_image) for p in single) == [(10, 12), (11, 12), (12, 10),
                                                                       (12, 11)]
    assert len(evaluation_pairs(content, "single_object", max_pairs=2, seed=1)) == 2


def test_match_on_any_same_category_instance_counts():
    pair = evaluation_pairs(parse_keypoints(HAND_WRITTEN), "multi_object")[0]
    diag = np.hypot(100, 80)
    assert pair_error(pair, [90.0, 70.0], 100, 80) == 0.0
    assert pair_error(pair, [8.0, 9.0], 100, 80) == pytest.approx(5.0 / diag)


def test_cdf_and_summary_on_hand_made_errors():
    e = np.array([0.0, 0.01, 0.03, 0.2])
    np.testing.assert_allclose(cdf(e, np.array([0.0, 0.01, 0.05, 1.0])), [0.25, 0.5, 0.75, 1.0])
    s = summarise(e)
    assert s["under_0.01"] == 0.5 and s["under_0.02"] == 0.5 and s["under_0.05"] == 0.75
    assert s["under_0.10"] == 0.75 and s["median"] == pytest.approx(0.02) and s["pairs"] == 4
    # AUC on [0, 0.1]: mean of (1, 0.9, 0.7, 0) = 0.65; numerically the integral of the CDF
    assert area_under_cdf(e) == pytest.approx(0.65)
    grid = np.linspace(0, 0.1, 200_001)
    assert np.trapezoid(cdf(e, grid), grid) / 0.1 == pytest.approx(0.65, abs=1e-4)
