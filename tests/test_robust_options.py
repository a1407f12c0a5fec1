"""Options that used to be accepted and then did something else, or ended in a traceback:
each is one ERROR line naming the option, before any work; an unknown command says so;
the temporary files of a killed write are removed by the writer's next run."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest
from bad_input_support import error_line, run_cli, small_checkpoint, sphere_benchmark

from cadon_viz.data import layout
from cadon_viz.model.checkpoint import checkpoint_dir
from cadon_viz.stale import remove_stale_temporaries
from cadon_viz.testing import write_sphere_scene


@pytest.fixture
def ds(tmp_path) -> Path:
    write_sphere_scene(tmp_path / "ds" / "s", n_frames=4, width=48, height=36)
    return tmp_path / "ds"


@pytest.fixture
def ckpt(tmp_path) -> Path:
    return small_checkpoint(tmp_path / "ckpt" / "model").with_suffix("")


def _no_work(monkeypatch) -> None:
    import cadon_viz.eval.correspondence as correspondence
    import cadon_viz.eval.landing as landing
    import cadon_viz.eval.tsne as tsne
    import cadon_viz.recon.tsdf as tsdf
    import cadon_viz.sim.presets as presets

    def computed(*_a, **_k):
        raise AssertionError("work started before the options were checked")

    for module, name in ((correspondence, "evaluate"), (landing, "sample_clicks"),
                         (tsne, "sample_pixels"), (tsdf, "reconstruct_scene"),
                         (presets, "generate_dataset")):
        monkeypatch.setattr(module, name, computed)


def test_a_reference_that_names_no_model_is_refused(capsys, monkeypatch, tmp_path, ds, ckpt):
    _no_work(monkeypatch)
    bench = tmp_path / "keypoints.json"
    bench.write_text(json.dumps(sphere_benchmark(ds)))
    code, text = run_cli(capsys, "eval", "correspondence", "--benchmark", bench, "--models",
                         ckpt, "--daisy", "--reference", "dno", "--out", tmp_path / "out")
    line = error_line(text)
    assert code == 1 and "--reference: 'dno' names no method being evaluated" in line, line
    assert "DAISY" in line


@pytest.mark.parametrize("args, words", [
    (["eval", "landing", "{ds}", "--models", "{ckpt}", "--frames-per-scene", "0"],
     "--frames-per-scene: must be at least 1, got 0"),
    (["eval", "landing", "{ds}", "--models", "{ckpt}", "--clicks-per-frame", "0"],
     "--clicks-per-frame: must be at least 1, got 0"),
    (["eval", "tsne", "{ds}", "--models", "{ckpt}", "--n-images", "0"],
     "--n-images: must be at least 1, got 0"),
    (["eval", "tsne", "{ds}", "--models", "{ckpt}", "--n-pixels", "0"],
     "--n-pixels: must be at least 1, got 0"),
    (["reconstruct", "{ds}", "--voxel-size", "0"],
     "--voxel-size: must be a positive number of metres, got 0.0"),
    (["reconstruct", "{ds}", "--voxel-size", "nan"],
     "--voxel-size: must be a positive number of metres, got nan"),
    (["generate", "--out", "{out}", "--preset", "tiny", "--width", "100000"],
     "--width: must be at most 4096 pixels, got 100000"),
    (["generate", "--out", "{out}", "--preset", "tiny", "--height", "0"],
     "--height: must be at least 8, got 0"),
])
def test_option_out_of_range_before_any_work(capsys, monkeypatch, tmp_path, ds, ckpt, args,
                                             words):
    _no_work(monkeypatch)
    out = tmp_path / "out"
    filled = [a.format(ds=ds, ckpt=ckpt, out=out) for a in args]
    if filled[0] == "eval":
        filled += ["--out", str(out)]
    code, text = run_cli(capsys, *filled)
    assert code == 1 and words in error_line(text), text
    assert not out.exists()


@pytest.mark.parametrize("args, words", [
    (["import-bopp", "--help"], "ERROR cadon-viz import-bopp: unknown command"),
    (["nonsense"], "ERROR cadon-viz nonsense: unknown command"),
    (["eval", "landign", "--help"], "ERROR cadon-viz eval landign: unknown command"),
])
def test_an_unknown_command_says_so_and_exits_2(capsys, args, words):
    code, text = run_cli(capsys, *args)
    assert code == 2 and words in error_line(text), text
    assert "usage:" not in text


def _stale(folder: Path, name: str, age_s: float = 3600.0) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_bytes(b"half a file")
    old = time.time() - age_s
    os.utime(path, (old, old))
    return path


def test_stale_temporaries_go_and_fresh_ones_stay(tmp_path):
    stale = _stale(tmp_path, ".model.json.abc123.tmp")
    fresh = _stale(tmp_path, ".model.json.def456.tmp", age_s=-60.0)  # another writer, now
    kept = _stale(tmp_path, "notes.tmp")  # not a temporary of the atomic writer
    assert remove_stale_temporaries(tmp_path) == [stale]
    assert fresh.exists() and kept.exists()
    assert remove_stale_temporaries(tmp_path / "missing") == []


def test_train_removes_what_a_killed_checkpoint_write_left(capsys, tmp_path, ds):
    out = tmp_path / "run"
    left = [_stale(checkpoint_dir(out), ".step_000001.safetensors.x1y2.tmp"),
            _stale(out, ".model.json.k9.tmp")]
    code, text = run_cli(capsys, "train", ds, "--out", out, "--iterations", "1",
                         "--network.backbone", "resnet18", "--network.no-imagenet",
                         "--no-progress")
    assert code == 0, text
    assert not any(p.exists() for p in left)
    assert (out / "model.json").is_file()


def test_reconstruct_removes_what_a_killed_fusion_left(capsys, ds):
    scene = ds / "s"
    mesh = layout.default_mesh_path(scene)
    left = [_stale(mesh.parent, f".{mesh.stem}.abcd1234{mesh.suffix}"),
            _stale(scene, ".scene.yaml.q1w2.tmp")]
    code, text = run_cli(capsys, "reconstruct", ds)
    assert code == 0, text
    assert not any(p.exists() for p in left) and mesh.is_file()
