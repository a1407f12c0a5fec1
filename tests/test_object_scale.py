"""scripts/object_scale.py: visible object areas and depths by scene kind."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cadon_viz.data.scene import ObjectInfo, SceneMeta
from cadon_viz.data.writer import SceneWriter

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "object_scale.py"
spec = importlib.util.spec_from_file_location("object_scale", SCRIPT)
scale = importlib.util.module_from_spec(spec)
spec.loader.exec_module(scale)

W, H = 40, 30
K = np.array([[40.0, 0, 20], [0, 40.0, 15], [0, 0, 1]])


def test_object_sizes_count_each_label_and_its_depth_with_depth_only():
    labels = np.zeros((4, 6), np.int32)
    labels[:2, :2] = 1
    labels[2:, 3:] = 5
    depth = np.full((4, 6), 0.5)
    depth[0, 0] = 0.0  # no depth: not in the median, still visible
    depth[2:, 3:] = 0.9
    assert scale.object_sizes(labels, depth) == [(4, 0.5), (6, 0.9)]
    assert scale.object_sizes(np.zeros((3, 3), np.int32), depth[:3, :3]) == []


def test_linear_scale_is_the_root_of_the_area_ratio():
    assert scale.linear_scale({"area_median": 400.0}, {"area_median": 100.0}) == 0.5
    assert scale.summarise([]) == {"objects": 0}


def _scene(root: Path, name: str, meta: SceneMeta, labels: np.ndarray, depth: float) -> None:
    writer = SceneWriter(root / name, K, W, H, meta)
    for i in range(2):
        writer.write_frame(i, np.zeros((H, W, 3), np.uint8),
                           np.where(labels > 0, depth, 1.0).astype(np.float32), labels > 0,
                           np.eye(4), instance_mask=labels if meta.kind == "multi_object"
                           else None)


def test_a_run_reports_both_kinds_and_the_clutter_scale(tmp_path):
    single = np.zeros((H, W), np.int32)
    single[5:25, 10:30] = 1  # 400 px at 0.3 m
    clutter = np.zeros((H, W), np.int32)
    clutter[2:12, 2:12] = 1  # 100 px each at 0.6 m
    clutter[15:25, 20:30] = 2
    _scene(tmp_path, "seq", SceneMeta(objects=(ObjectInfo(1, "can_1", "can"),)), single, 0.3)
    _scene(tmp_path, "clutter", SceneMeta(kind="multi_object", split="test", objects=(
        ObjectInfo(1, "can_1", "can"), ObjectInfo(2, "can_2", "can"))), clutter, 0.6)
    out = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), "--every", "1",
                          "--out", str(tmp_path / "r.json")],
                         capture_output=True, text=True, check=True)
    record = json.loads(out.stdout.strip().splitlines()[-1])
    assert record == json.loads((tmp_path / "r.json").read_text())
    kinds = record["kinds"]
    assert (kinds["single_object"]["objects"], kinds["multi_object"]["objects"]) == (2, 4)
    assert kinds["single_object"]["area_median"] == 400
    assert kinds["multi_object"]["area_median"] == 100
    assert kinds["single_object"]["depth_median"] == pytest.approx(0.3, abs=1e-3)
    assert kinds["multi_object"]["depth_median"] == pytest.approx(0.6, abs=1e-3)
    assert record["clutter_linear_scale"] == 0.5
    assert "0.50x as large" in out.stdout


def test_a_bad_every_is_refused_by_name(tmp_path):
    out = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), "--every", "0"],
                         capture_output=True, text=True)
    assert out.returncode != 0 and "--every" in out.stderr
