"""scripts/context_sweep.py end to end on the tiny preset: every setting against the plain
search and against the default one, on the same clicks and pairs."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest
import torch

from cadon_viz.cli import main

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "context_sweep.py"
spec = importlib.util.spec_from_file_location("context_sweep", SCRIPT)
sweep = importlib.util.module_from_spec(spec)
spec.loader.exec_module(sweep)


@pytest.fixture(scope="module")
def model_and_keypoints(tiny_sim, tiny_don, tmp_path_factory):
    root = tmp_path_factory.mktemp("context_sweep")
    keypoints = root / "keypoints.json"
    with pytest.raises(SystemExit) as e:
        main(["benchmark", str(tiny_sim), "--out", str(keypoints), "--frames-per-scene", "2"])
    assert e.value.code == 0
    return tiny_don, keypoints


def test_the_sweep_pairs_every_setting_with_the_plain_and_the_default_search(
        tiny_sim, model_and_keypoints, tmp_path):
    model, keypoints = model_and_keypoints
    out = tmp_path / "sweep"
    sweep.main(tiny_sim, keypoints, model, weights=[4.0], radii=[0.0175, 0.0375], out=out,
               max_pairs=40, versus=(4.0, 0.0375), min_window=True)
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    assert set(rows) == {"weight 0, radius 0", "weight 4, radius 0.0175",
                         "weight 4, radius 0.0375", "weight 4, radius min"}
    plain, default = rows["weight 0, radius 0"], rows["weight 4, radius 0.0375"]
    assert plain["clicks_paired"]["difference"] == 0 == plain["multi_object_paired"]["difference"]
    assert default["clicks_versus"]["difference"] == 0
    assert default["multi_object_versus"]["difference"] == 0
    for r in rows.values():  # both pairings read the same matches
        assert r["clicks_versus"]["difference"] == pytest.approx(
            r["clicks_paired"]["difference"] - default["clicks_paired"]["difference"])
    assert "multi-object - W 4, r 0.0375" in (out / "sweep.md").read_text()


def test_without_the_default_among_the_settings_there_is_no_versus_pairing(
        tiny_sim, model_and_keypoints, tmp_path):
    model, keypoints = model_and_keypoints
    sweep.main(tiny_sim, keypoints, model, weights=[2.0], radii=[0.0175], out=tmp_path,
               max_pairs=20)
    rows = json.loads((tmp_path / "sweep.json").read_text())["rows"]
    assert all("clicks_versus" not in r for r in rows.values())
    assert " - W " not in (tmp_path / "sweep.md").read_text()


def test_the_min_window_is_each_pixels_smallest_context_over_the_radii():
    g = torch.Generator().manual_seed(0)
    target, objects = torch.randn(4, 40, 50, generator=g), torch.randn(6, 4, generator=g)
    images = sweep.contexts(target, objects, [0.02, 0.06])
    low = images[sweep.MIN_WINDOW]
    assert (low <= images[0.02]).all() and (low <= images[0.06]).all()
    assert ((low == images[0.02]) | (low == images[0.06])).all()
    assert (low < images[0.02]).any() and (low < images[0.06]).any()  # each window wins somewhere


def test_the_sweep_leaves_gradients_on_for_what_runs_after_it():
    assert torch.is_grad_enabled()  # main runs under no_grad, not by switching it off
