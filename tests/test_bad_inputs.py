"""What a user may get wrong, and the one-line error each gets (exit 1, no traceback).

Datasets, training options, checkpoints, benchmarks, shipping and output folders; the
simulator and the servers are in test_bad_inputs_sim.py.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
import tyro
from bad_input_support import (
    edit_json,
    error_line,
    read_only,
    run_cli,
    small_checkpoint,
    sphere_benchmark,
)

from cadon_viz.data import Dataset, layout
from cadon_viz.data.check import check_dataset
from cadon_viz.data.files import FILE_MODE
from cadon_viz.data.keypoints import parse_keypoints
from cadon_viz.errors import OptionError
from cadon_viz.eval.consistency import check_against_dataset
from cadon_viz.model.checkpoint import CheckpointError
from cadon_viz.model.infer import DescriptorModel
from cadon_viz.testing import write_sphere_scene
from cadon_viz.train.config import TrainConfig


@pytest.fixture
def ds(tmp_path):
    write_sphere_scene(tmp_path / "ds" / "s", n_frames=4, width=48, height=36)
    return tmp_path / "ds"


@pytest.fixture
def empty_ds(tmp_path, ds):
    """A dataset whose one scene lists no frame: pose_data.yaml is ``{}``."""
    scene = tmp_path / "empty" / "e"
    layout.images_dir(scene).mkdir(parents=True)
    layout.camera_info_path(scene).write_text(layout.camera_info_path(ds / "s").read_text())
    layout.pose_data_path(scene).write_text("{}\n")
    return scene.parent


@pytest.fixture
def bench(tmp_path, ds):
    path = tmp_path / "keypoints.json"
    path.write_text(json.dumps(sphere_benchmark(ds)))
    return path


@pytest.fixture
def ckpt(tmp_path):
    return small_checkpoint(tmp_path / "ckpt" / "model").with_suffix("")


# --------------------------------------------------------------------------- the dataset


def test_check_reports_a_scene_without_frames(empty_ds):
    found = [(p.path.name, p.reason) for p in check_dataset(empty_ds, progress=False)]
    assert ("pose_data.yaml", "lists no frame: the scene is empty") in found


def test_check_reports_mixed_resolutions(ds):
    write_sphere_scene(ds / "t", n_frames=2, width=64, height=48)
    reasons = [p.reason for p in check_dataset(ds, progress=False)]
    assert any("mixed image sizes: 48x36" in r and "64x48" in r for r in reasons), reasons


def test_check_reports_an_rgba_colour_image(ds):
    rgb_file = layout.rgb_path(ds / "s", 1)
    rgb = cv2.imread(str(rgb_file))
    cv2.imwrite(str(rgb_file), np.dstack([rgb, np.full(rgb.shape[:2], 128, np.uint8)]))
    found = [(p.path, p.reason) for p in check_dataset(ds, progress=False)]
    assert any(p == rgb_file and "alpha channel" in r for p, r in found), found


def test_reconstruct_of_a_scene_without_frames(capsys, empty_ds):
    code, text = run_cli(capsys, "reconstruct", empty_ds)
    assert code == 1 and "pose_data.yaml: lists no frame" in error_line(text)


def test_reconstruct_writes_the_mesh_readable_like_every_other_file(capsys, ds):
    assert run_cli(capsys, "reconstruct", ds)[0] == 0
    mode = layout.default_mesh_path(ds / "s").stat().st_mode & 0o777
    assert mode == FILE_MODE


# --------------------------------------------------------------------------- training options


@pytest.mark.parametrize("args, words", [
    (["--iterations", "0"], "--iterations: must be at least 1, got 0"),
    (["--iterations", "-5"], "--iterations: must be at least 1, got -5"),
    (["--height", "32"], "--height: needs --width too"),
    (["--width", "32"], "--width: needs --height too"),
])
def test_train_option_out_of_range(capsys, tmp_path, ds, args, words):
    code, text = run_cli(capsys, "train", ds, "--out", tmp_path / "run", *args)
    assert code == 1 and words in error_line(text)
    assert not (tmp_path / "run").exists()


def test_train_config_errors_are_value_errors_naming_the_option():
    with pytest.raises(ValueError, match="--batch-size"):
        TrainConfig(batch_size=0)
    assert issubclass(OptionError, ValueError)


def test_train_on_scenes_without_frames_says_so(capsys, tmp_path, empty_ds):
    code, text = run_cli(capsys, "train", empty_ds, "--out", tmp_path / "run")
    line = error_line(text)
    assert code == 1 and "no training sequence has a frame" in line and "test split" not in line


# --------------------------------------------------------------------------- output folders


@pytest.mark.parametrize("command",
                         ["train", "generate", "benchmark", "eval", "tsne", "classify"])
def test_read_only_output_fails_before_any_work(capsys, monkeypatch, tmp_path, ds, bench,
                                                ckpt, command):
    import cadon_viz.eval.classify as classify
    import cadon_viz.eval.correspondence as correspondence
    import cadon_viz.sim.presets as presets
    import cadon_viz.train.loop as loop

    def computed(*_a, **_k):
        raise AssertionError("work started before the output was checked")

    for module, name in ((loop, "run_training"), (presets, "generate_dataset"),
                         (correspondence, "evaluate"), (classify, "classify_table")):
        monkeypatch.setattr(module, name, computed)
    out = read_only(tmp_path / "ro", monkeypatch) / "out"
    args = {
        "train": ["train", ds, "--out", out],
        "generate": ["generate", "--out", out, "--preset", "tiny"],
        "benchmark": ["benchmark", ds, "--out", out / "keypoints.json"],
        "eval": ["eval", "correspondence", "--benchmark", bench, "--daisy", "--out", out],
        "tsne": ["eval", "tsne", ds, "--models", ckpt, "--out", out],
        "classify": ["eval", "classify", ds, "--featurisers", "raw", "--out", out],
    }[command]
    code, text = run_cli(capsys, *args)
    assert code == 1 and "cannot write there" in error_line(text), text


def test_reconstruct_into_a_read_only_scene(capsys, monkeypatch, ds):
    read_only(ds / "s" / "processed", monkeypatch)
    code, text = run_cli(capsys, "reconstruct", ds)
    assert code == 1 and "processed: cannot write there" in error_line(text)
    assert not layout.default_mesh_path(ds / "s").exists()


@pytest.mark.parametrize("command", ["train", "generate", "eval"])
def test_output_folder_that_is_a_file(capsys, tmp_path, ds, bench, command):
    afile = tmp_path / "afile"
    afile.write_text("keep me\n")
    args = {"train": ["train", ds, "--out", afile],
            "generate": ["generate", "--out", afile, "--preset", "tiny"],
            "eval": ["eval", "correspondence", "--benchmark", bench, "--daisy",
                     "--out", afile]}[command]
    code, text = run_cli(capsys, *args)
    assert code == 1 and f"--out {afile}: is a file, not a folder" in error_line(text)
    assert afile.read_text() == "keep me\n"


# --------------------------------------------------------------------------- the benchmark


@pytest.mark.parametrize("record, words", [
    ({"width": 1000, "height": 1000, "u": 900.0, "v": 900.0},
     "declares 1000x1000, but the dataset's frames are 48x36"),
    ({"frame": 99}, "the scene has no frame 99"),
    ({"scene": "nowhere"}, "no scene 'nowhere'"),
])
def test_benchmark_images_must_be_frames_of_the_dataset(capsys, tmp_path, ds, record, words):
    path = tmp_path / "keypoints.json"
    path.write_text(json.dumps(sphere_benchmark(ds, **record)))
    code, text = run_cli(capsys, "eval", "correspondence", "--benchmark", path, "--daisy",
                         "--out", tmp_path / "eval")
    line = error_line(text)
    assert code == 1 and str(path) in line and words in line, line
    assert not (tmp_path / "eval" / "metrics.json").exists()


def test_benchmark_check_lists_every_bad_image(tmp_path, ds):
    body = sphere_benchmark(ds, frame=99)
    body["images"].append({**body["images"][0], "id": 2, "frame": 0, "width": 10})
    body["instances"].append({"id": 2, "image": 2, "category": 1, "object_id": 1})
    body["keypoints"].append({**body["keypoints"][0], "instance": 2, "u": 1.0})
    content = parse_keypoints(body, tmp_path / "k.json")
    with pytest.raises(Exception) as e:
        check_against_dataset(content, Dataset.open(ds), tmp_path / "k.json")
    assert len(e.value.problems) == 2


# --------------------------------------------------------------------------- checkpoints


def _save_weights(stem, fn):
    from safetensors.torch import load_file, save_file

    weights = load_file(f"{stem}.safetensors")
    fn(weights)
    save_file(weights, f"{stem}.safetensors")


def test_non_finite_weights_are_refused_naming_the_tensor(capsys, tmp_path, ds, ckpt):
    _save_weights(ckpt, lambda w: w["head.weight"].view(-1)[:2].fill_(float("nan")))
    with pytest.raises(CheckpointError, match=r"'head.weight' holds NaN or inf \(2 of"):
        DescriptorModel.load(ckpt, device="cpu")
    code, text = run_cli(capsys, "eval", "tsne", ds, "--models", ckpt, "--out", tmp_path / "t")
    assert code == 1 and "head.weight" in error_line(text)


@pytest.mark.parametrize("damage, words", [
    (lambda p: p.write_bytes(p.read_bytes()[:100]), "not a readable safetensors file"),
    (lambda p: p.write_bytes(b"garbage" * 10), "not a readable safetensors file"),
    (lambda p: p.unlink(), "checkpoint file is missing"),
])
def test_truncated_garbage_or_missing_weights(capsys, tmp_path, ds, ckpt, damage, words):
    damage(ckpt.with_suffix(".safetensors"))
    code, text = run_cli(capsys, "eval", "tsne", ds, "--models", ckpt, "--out", tmp_path / "t")
    line = error_line(text)
    assert code == 1 and "model.safetensors" in line and words in line


@pytest.mark.parametrize("network, words", [
    ({"backbone": "resnet18", "descriptor_dim": 5}, "'head.weight' has shape (3, 512, 1, 1)"),
    ({"backbone": "resnet50", "descriptor_dim": 3}, "do not fit the resnet50 network with D=3"),
    ({"backbone": "vgg16", "descriptor_dim": 3}, "bad network description"),
    ({"backbone": "resnet18", "descriptor_dim": "three"}, "bad network description"),
])
def test_card_that_does_not_fit_its_weights(capsys, tmp_path, ds, ckpt, network, words):
    edit_json(ckpt.with_suffix(".json"), lambda d: d.update(network=network))
    with pytest.raises(CheckpointError, match="model"):
        DescriptorModel.load(ckpt, device="cpu")
    code, text = run_cli(capsys, "eval", "tsne", ds, "--models", ckpt, "--out", tmp_path / "t")
    assert code == 1 and words in error_line(text)


def test_wrongly_shaped_tensor(ckpt):
    _save_weights(ckpt, lambda w: w.update({"head.bias": torch.zeros(7)}))
    with pytest.raises(CheckpointError, match=r"'head.bias' has shape \(7,\)"):
        DescriptorModel.load(ckpt, device="cpu")


# --------------------------------------------------------------------------- shipping


def test_ship_refuses_to_overwrite_its_input(capsys, ckpt):
    before = ckpt.with_suffix(".json").read_text()
    code, text = run_cli(capsys, "ship", ckpt.with_suffix(".safetensors"), "--out", ckpt)
    assert code == 1 and "--out" in error_line(text) and "being shipped" in text
    assert ckpt.with_suffix(".json").read_text() == before


def test_ship_of_a_shipped_checkpoint_keeps_its_card(capsys, tmp_path, ckpt):
    first, second = tmp_path / "a" / "one", tmp_path / "b" / "two"
    assert run_cli(capsys, "ship", ckpt, "--out", first, "--notes", "kept")[0] == 0
    edit_json(first.with_suffix(".json"), lambda d: d["card"].update(
        resolution=[48, 36], metrics={"single_object": {"median": 0.1}},
        metrics_command="cadon-viz eval correspondence x"))
    assert run_cli(capsys, "ship", first, "--out", second)[0] == 0
    card = json.loads(second.with_suffix(".json").read_text())["card"]
    assert card["notes"] == "kept" and card["resolution"] == [48, 36]
    assert card["metrics"] == {"single_object": {"median": 0.1}}
    assert card["metrics_command"] == "cadon-viz eval correspondence x"


@pytest.mark.parametrize("content, words", [
    ("{not json", "not valid JSON (line 1"),
    ("[1, 2]", "expected {target kind: {model: figures}}"),
    ('{"single_object": {"other": {}}}', "no figures for model"),
    (None, "file is missing"),
])
def test_ship_with_a_malformed_metrics_file(capsys, tmp_path, ckpt, content, words):
    metrics = tmp_path / "metrics.json"
    if content is not None:
        metrics.write_text(content)
    code, text = run_cli(capsys, "ship", ckpt, "--out", tmp_path / "x", "--metrics", metrics)
    line = error_line(text)
    assert code == 1 and f"--metrics {metrics}" in line and words in line, line
    assert not os.path.exists(tmp_path / "x.json")


# --------------------------------------------------------------------------- the entry point


def test_an_os_error_anywhere_is_one_line_naming_the_file(capsys, monkeypatch, tmp_path):
    import errno

    import cadon_viz.data.commands as commands

    def check(dataset: tyro.conf.Positional[Path]) -> int:
        """Stands in for a command that hits a full disk."""
        raise OSError(errno.ENOSPC, "No space left on device", str(dataset / "x.png"))

    monkeypatch.setattr(commands, "check", check)
    code, text = run_cli(capsys, "check", tmp_path)
    assert code == 1 and error_line(text) == f"ERROR {tmp_path / 'x.png'}: no space left on device"
