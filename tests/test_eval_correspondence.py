"""Correspondence evaluation end to end on analytic scenes with known-answer describers."""

import numpy as np
import pytest
import torch

from cadon_viz.data import Dataset, ObjectInfo, SceneMeta, layout
from cadon_viz.data.files import atomic_write_yaml
from cadon_viz.data.keypoints import parse_keypoints
from cadon_viz.eval.correspondence import evaluate, plot_cdfs
from cadon_viz.eval.daisy import Daisy
from cadon_viz.geometry import invert_transform, project, transform_points, visible_in
from cadon_viz.testing import write_sphere_scene

NORTH = np.array([[0.0, 0.0, 0.1]])  # top of the sphere, seen by every ring camera


class ColourIsNormal:
    """The test sphere is coloured by its normal, so colour is an exact descriptor."""

    def describe(self, images):
        return torch.from_numpy(np.asarray(images)).permute(0, 3, 1, 2).float() / 255.0


class Constant:
    def describe(self, images):
        b, h, w, _ = np.asarray(images).shape
        return torch.zeros(b, 2, h, w)


@pytest.fixture(scope="module")
def benchmark(tmp_path_factory):
    root = tmp_path_factory.mktemp("bench")
    for name in ("seq_a", "seq_b", "clutter"):
        write_sphere_scene(root / name, n_frames=3, width=96, height=72)
    meta = SceneMeta("multi_object", (ObjectInfo(1, "sphere_1", "sphere"),))
    atomic_write_yaml(layout.scene_meta_path(root / "clutter"), meta.to_dict())
    dataset = Dataset.open(root)
    images, instances, keypoints = [], [], []
    for scene in dataset:
        for frame in scene.frames:
            uv, z = project(transform_points(invert_transform(frame.T_world_camera), NORTH),
                            frame.K)
            assert visible_in(uv, z, np.asarray(frame.depth()), abs_tol=0.01).all()
            image_id = len(images) + 1
            images.append({"id": image_id, "scene": scene.name, "frame": frame.index,
                           "file": str(frame.rgb_path.relative_to(root)), "width": 96,
                           "height": 72, "kind": scene.meta.kind})
            instances.append({"id": image_id, "image": image_id, "category": 1, "object_id": 1})
            keypoints.append({"instance": image_id, "name": "north", "u": float(uv[0, 0]),
                              "v": float(uv[0, 1]), "visibility": 2})
    content = parse_keypoints({
        "schema_version": 1,
        "categories": [{"id": 1, "name": "sphere", "keypoints": ["north"]}],
        "images": images, "instances": instances, "keypoints": keypoints,
        "provenance": {"annotator": "test"},
    })
    return dataset, content


def test_exact_describer_scores_near_zero_and_constant_one_fails(benchmark, tmp_path):
    dataset, content = benchmark
    results = {}
    for kind, pairs in (("single_object", 18), ("multi_object", 18)):
        res = evaluate(dataset, content, {"exact": ColourIsNormal(), "constant": Constant()},
                       kind, progress=False)
        exact, constant = res["exact"].metrics(), res["constant"].metrics()
        assert exact["pairs"] == pairs  # 6 query frames x 3 frames of each other scene
        assert exact["under_0.02"] == 1.0 and exact["median_3d_m"] < 0.01
        assert constant["under_0.10"] == 0.0 and constant["median"] > 0.3
        results[kind] = res
    figure = plot_cdfs(results, tmp_path / "cdf.png")
    assert figure.stat().st_size > 10_000


def test_daisy_runs_as_a_method(benchmark):
    dataset, content = benchmark
    res = evaluate(dataset, content, {"DAISY": Daisy()}, "multi_object", max_pairs=4,
                   progress=False)
    m = res["DAISY"].metrics()
    assert m["pairs"] == 4 and 0.0 <= m["median"] < 1.0


class Counting:
    """The exact describer, counting the frames it describes as clutter and as any other."""

    def __init__(self):
        self.calls = {"frames": 0, "clutter": 0}

    def describe(self, images):
        self.calls["frames"] += 1
        return ColourIsNormal().describe(images)

    def describe_clutter(self, images):
        self.calls["clutter"] += 1
        return Constant().describe(images)


def test_clutter_frames_are_described_by_the_clutter_rule_and_only_they(benchmark):
    dataset, content = benchmark
    counting = Counting()
    single = evaluate(dataset, content, {"m": counting}, "single_object", progress=False)
    assert counting.calls["clutter"] == 0 and single["m"].metrics()["under_0.02"] == 1.0
    multi = evaluate(dataset, content, {"m": counting}, "multi_object", progress=False)
    assert counting.calls["clutter"] == 3  # the clutter scene's three frames, once each
    assert multi["m"].metrics()["under_0.10"] == 0.0  # the clutter rule's (constant) answer


def test_the_command_pairs_each_clutter_scale_with_its_model(benchmark, tmp_path):
    import json

    from cadon_viz.cli import main
    from cadon_viz.data.keypoints import save_keypoints
    from cadon_viz.model.network import NetworkConfig
    from cadon_viz.train.config import TrainConfig
    from cadon_viz.train.loop import run_training

    dataset, content = benchmark
    run_training(dataset.root, tmp_path / "don", "don", TrainConfig(
        iterations=1, network=NetworkConfig(backbone="resnet18", imagenet=False)),
        progress=False)
    save_keypoints(tmp_path / "keypoints.json", content)
    with pytest.raises(SystemExit) as e:
        main(["eval", "correspondence", "--benchmark", str(tmp_path / "keypoints.json"),
              "--dataset", str(dataset.root), "--models", str(tmp_path / "don"), "--daisy",
              "--reference", "DAISY", "--clutter-scales", "2", "--out", str(tmp_path / "c")])
    assert e.value.code == 0
    metrics = json.loads((tmp_path / "c" / "metrics.json").read_text())
    assert set(metrics["multi_object"]) == {"don", "don@clutter2", "DAISY"}
    assert set(metrics["paired"]["multi_object"]) == {
        "don - DAISY", "don@clutter2 - DAISY", "don@clutter2 - don"}
    same = metrics["paired"]["single_object"]["don@clutter2 - don"]["under_0.05"]
    assert same["difference"] == 0.0  # single-object frames are described as before
    with pytest.raises(SystemExit) as e:  # and with the object context: NAME+context
        main(["eval", "correspondence", "--benchmark", str(tmp_path / "keypoints.json"),
              "--dataset", str(dataset.root), "--models", str(tmp_path / "don"),
              "--object-context", "4", "--out", str(tmp_path / "ctx")])
    assert e.value.code == 0
    metrics = json.loads((tmp_path / "ctx" / "metrics.json").read_text())
    assert set(metrics["multi_object"]) == {"don", "don+context"}
    assert set(metrics["paired"]["multi_object"]) == {"don+context - don"}
    same = metrics["paired"]["single_object"]["don+context - don"]["under_0.05"]
    assert same["difference"] == 0.0  # single-object targets keep the plain best match


def test_the_object_context_search_keeps_exact_matches_and_describes_as_its_model(benchmark):
    from cadon_viz.eval.methods import WithContext
    from cadon_viz.model.context import ObjectContext

    class ExactCounting(Counting):
        def describe_clutter(self, images):
            self.calls["clutter"] += 1
            return ColourIsNormal().describe(images)

    dataset, content = benchmark
    counting = ExactCounting()
    method = WithContext(counting, ObjectContext(weight=2.0))
    for kind in ("single_object", "multi_object"):
        res = evaluate(dataset, content, {"m+context": method}, kind, progress=False)
        assert res["m+context"].metrics()["under_0.05"] == 1.0
    assert counting.calls["clutter"] == 3  # its model's clutter rule, through the wrapper


def test_the_object_context_changes_clutter_targets_only(benchmark, monkeypatch):
    import cadon_viz.eval.correspondence as correspondence
    from cadon_viz.eval.methods import WithContext
    from cadon_viz.model.context import ObjectContext

    def nowhere(*args, **kwargs):
        return 0, 0  # a context match that is always wrong

    monkeypatch.setattr(correspondence, "context_match", nowhere)
    dataset, content = benchmark
    method = {"m+context": WithContext(ColourIsNormal(), ObjectContext(weight=2.0))}
    single = evaluate(dataset, content, method, "single_object", progress=False)
    multi = evaluate(dataset, content, method, "multi_object", progress=False)
    assert single["m+context"].metrics()["under_0.02"] == 1.0  # the plain best match
    assert multi["m+context"].metrics()["under_0.05"] < 1.0  # the context's answer
