"""Training refuses what it cannot train faithfully: a resume with other settings or data,
a loss that leaves the finite numbers, data without matches, options out of range."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from bad_input_support import error_line, run_cli

from cadon_viz.data import layout
from cadon_viz.data.scene_files import read_depth, read_pose_data
from cadon_viz.model.checkpoint import list_checkpoints, load_checkpoint
from cadon_viz.model.network import NetworkConfig
from cadon_viz.testing import write_sphere_scene
from cadon_viz.train.config import TrainConfig, resume_conflicts
from cadon_viz.train.loop import run_training

SMALL = ["--network.backbone", "resnet18", "--network.no-imagenet", "--no-progress",
         "--checkpoint-every", "1"]
CONFIG = TrainConfig(iterations=2, checkpoint_every=1,
                     network=NetworkConfig(backbone="resnet18", imagenet=False))


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> tuple[Path, Path]:
    """A dataset and a finished two-step ``don`` run on it (resumes below must not touch it)."""
    root = tmp_path_factory.mktemp("robust_train")
    write_sphere_scene(root / "ds" / "s", n_frames=4, width=48, height=36)
    run_training(root / "ds", root / "run", "don", CONFIG, progress=False)
    return root / "ds", root / "run"


def _snapshot(run: Path) -> dict[str, bytes]:
    return {str(p.relative_to(run)): p.read_bytes() for p in sorted(run.rglob("*"))
            if p.is_file()}


@pytest.mark.parametrize("args, words", [
    (["--variant", "don-hard"], "variant: 'don' -> 'don-hard'"),
    (["--network.descriptor-dim", "4"], "network.descriptor_dim: 5 -> 4"),
    (["--sampling.num-matches", "10"], "sampling.num_matches: 1000 -> 10"),
    (["--augmentation.flip", "0.5"], "augmentation.flip: 0.0 -> 0.5"),
    (["--no-augment"], "augment: True -> False"),
    (["--class-aware.classes", "3"], "class_aware.classes: 2 -> 3"),
    (["--class-aware.graph.walk-length", "7"], "class_aware.graph.walk_length:"),
])
def test_resume_with_other_settings_is_refused_naming_them(capsys, trained, args, words):
    ds, run = trained
    before = _snapshot(run)
    code, text = run_cli(capsys, "train", ds, "--out", run, "--iterations", "3", *SMALL, *args)
    line = error_line(text)
    assert code == 1 and words in line and "another --out" in line, line
    assert _snapshot(run) == before  # the finished run is not relabelled
    assert json.loads((run / "model.json").read_text())["variant"] == "don"


def test_resume_on_another_dataset_is_refused(capsys, tmp_path, trained):
    ds, run = trained
    write_sphere_scene(tmp_path / "other" / "s", n_frames=5, width=48, height=36)
    before = _snapshot(run)
    code, text = run_cli(capsys, "train", tmp_path / "other", "--out", run, *SMALL,
                         "--iterations", "2")
    line = error_line(text)
    assert code == 1 and "dataset: '1 sequences, 4 frames, sha256 " in line, line
    assert "-> '1 sequences, 5 frames, sha256 " in line
    assert _snapshot(run) == before


def test_resume_on_the_same_dataset_moved_elsewhere_goes_on(capsys, tmp_path, trained):
    ds, run = trained
    shutil.copytree(ds, tmp_path / "moved")  # new mtimes, same content
    shutil.copytree(run, tmp_path / "run")
    code, text = run_cli(capsys, "train", tmp_path / "moved", "--out", tmp_path / "run",
                         *SMALL, "--iterations", "3")
    assert code == 0 and "trained steps 2..3" in text, text


def test_an_older_run_without_variant_or_dataset_record_is_not_compared(tmp_path, trained):
    ds, run = trained
    shutil.copytree(run, tmp_path / "run")
    for _, stem in list_checkpoints(tmp_path / "run"):
        record = stem.with_name(stem.name + ".json")
        meta = json.loads(record.read_text())
        del meta["variant"], meta["dataset"], meta["train"]["sampling"]
        record.write_text(json.dumps(meta))
    other = TrainConfig(iterations=3, checkpoint_every=1, network=CONFIG.network,
                        sampling=CONFIG.sampling.__class__(num_matches=10))
    result = run_training(ds, tmp_path / "run", "don", other, progress=False)
    assert (result.start_step, result.final_step) == (2, 3)


def test_resume_conflicts_expand_every_setting_under_a_group():
    saved = CONFIG.to_dict()
    changed = TrainConfig(iterations=9, keep_checkpoints=5, network=CONFIG.network,
                          augmentation=CONFIG.augmentation.__class__(rotation_deg=0.0))
    assert resume_conflicts(saved, changed.to_dict()) == ["augmentation.rotation_deg: 15.0 -> 0.0"]
    assert resume_conflicts(saved | {"variant": "don"},
                            CONFIG.to_dict() | {"variant": "don-soft"}) == [
        "variant: 'don' -> 'don-soft'"]


# --------------------------------------------------------------------------- non-finite loss


def test_a_loss_that_becomes_nan_stops_training_and_keeps_the_last_checkpoint(
        capsys, monkeypatch, tmp_path, trained):
    import cadon_viz.train.loop as loop

    ds, _ = trained
    real, calls = loop.total_loss, []

    def nan_at_third(descriptors, terms, margin):
        loss, parts = real(descriptors, terms, margin)
        calls.append(1)
        return (loss * float("nan") if len(calls) == 3 else loss), parts

    monkeypatch.setattr(loop, "total_loss", nan_at_third)
    run = tmp_path / "run"
    code, text = run_cli(capsys, "train", ds, "--out", run, *SMALL, "--iterations", "5")
    line = error_line(text)
    assert code == 1 and "training stopped at step 3: the loss is nan (not finite)" in line
    assert "step_000002 is kept" in line and "--lr" in line, line
    assert [step for step, _ in list_checkpoints(run)] == [1, 2]
    weights, _, _ = load_checkpoint(run / "checkpoints" / "step_000002")
    assert all(torch.isfinite(w).all() for w in weights.values() if w.is_floating_point())
    assert not (run / "model.json").exists()


def test_a_huge_learning_rate_stops_at_the_first_non_finite_value(capsys, tmp_path, trained):
    ds, _ = trained
    run = tmp_path / "run"
    code, text = run_cli(capsys, "train", ds, "--out", run, *SMALL, "--iterations", "6",
                         "--lr", "1e30")
    line = error_line(text)
    assert code == 1 and "training stopped at step" in line, line
    assert not (run / "model.json").exists()
    for _, stem in list_checkpoints(run):  # whatever was kept reads back (finite weights)
        load_checkpoint(stem)


# --------------------------------------------------------------------------- no matches


def test_training_on_depth_in_metres_stops_for_want_of_matches(capsys, tmp_path):
    scene = write_sphere_scene(tmp_path / "ds" / "s", n_frames=4, width=48, height=36)
    for index in read_pose_data(layout.pose_data_path(scene)):
        path = layout.depth_path(scene, index)
        metres = read_depth(path)
        cv2.imwrite(str(path), np.round(metres).astype(np.uint16))  # 0 or 1 "mm"
    code, text = run_cli(capsys, "train", tmp_path / "ds", "--out", tmp_path / "run", *SMALL,
                         "--iterations", "3")
    line = error_line(text)
    assert code == 1 and "the first 3 training step(s) found no match" in line, line
    assert "millimetres" in line and "cadon-viz check" in line
    assert not (tmp_path / "run" / "model.json").exists()


# --------------------------------------------------------------------------- options


@pytest.mark.parametrize("args, words", [
    (["--lr", "inf"], "--lr: must be a positive finite number, got inf"),
    (["--lr", "nan"], "--lr: must be a positive finite number, got nan"),
    (["--lr", "0"], "--lr: must be a positive finite number, got 0.0"),
    (["--margin", "-1"], "--margin: must be a positive finite number, got -1.0"),
    (["--keep-checkpoints", "0"], "--keep-checkpoints: must be at least 1, got 0"),
    (["--max-cached-frames", "0"], "--max-cached-frames: must be at least 1, got 0"),
    (["--device", "foo"], "--device: 'foo' is not a torch device"),
])
def test_train_options_out_of_range(capsys, tmp_path, trained, args, words):
    ds, _ = trained
    code, text = run_cli(capsys, "train", ds, "--out", tmp_path / "run", *SMALL,
                         "--iterations", "1", *args)
    assert code == 1 and words in error_line(text), text
    assert not (tmp_path / "run").exists()


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without a GPU")
def test_train_on_cuda_without_a_gpu(capsys, tmp_path, trained):
    ds, _ = trained
    code, text = run_cli(capsys, "train", ds, "--out", tmp_path / "run", *SMALL,
                         "--iterations", "1", "--device", "cuda")
    assert code == 1 and "--device: cuda: this machine has no usable CUDA GPU" in error_line(
        text)
    assert not (tmp_path / "run").exists()
