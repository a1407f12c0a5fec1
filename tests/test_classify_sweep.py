"""scripts/classify_sweep.py: the pairs a graph joins by kind, the seed summary, a run."""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cadon_viz.testing import write_tinted_instances

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "classify_sweep.py"
spec = importlib.util.spec_from_file_location("classify_sweep", SCRIPT)
sweep = importlib.util.module_from_spec(spec)
spec.loader.exec_module(sweep)


def test_edge_shares_split_pairs_by_instance_and_category():
    objects = ["a", "a", "b", "c"]
    categories = ["x", "x", "x", "y"]
    w = np.zeros((4, 4))
    w[0, 1] = w[1, 0] = 0.5  # one instance: joined
    w[0, 2] = w[2, 0] = 0.1  # a-b, one category: one of the two such pairs
    w[3, 3] = 9.0  # the diagonal never counts
    shares = sweep.edge_shares(w, objects, categories)
    assert shares["same_instance"] == 1.0
    assert shares["same_category"] == 0.5
    assert shares["other_category"] == 0.0
    alone = sweep.edge_shares(np.zeros((2, 2)), ["a", "b"], ["x", "y"])
    assert math.isnan(alone["same_instance"]) and alone["other_category"] == 0.0


def test_summary_counts_the_seeds_at_target():
    s = sweep.summarise([1.0, 0.833, 0.97, 0.5], target=0.97)
    assert s["runs"] == 4 and s["at_target"] == 2 and s["min"] == 0.5
    assert s["mean"] == pytest.approx(0.82575) and s["std"] > 0


def test_a_small_sweep_runs_and_writes_every_seed(tmp_path):
    root = write_tinted_instances(tmp_path / "data")
    out = subprocess.run(
        [sys.executable, str(SCRIPT), str(root), "--n-global", "8", "2", "--seeds", "0", "1",
         "--featurisers", "raw", "--out", str(tmp_path / "sweep.json")],
        capture_output=True, text=True, check=True)
    rows = json.loads(out.stdout.strip().splitlines()[-1])
    assert [r["n_global"] for r in rows] == [8, 2]
    assert all(len(r["full_model"]) == 2 and len(r["features"]) == 2 for r in rows)
    assert json.loads((tmp_path / "sweep.json").read_text()) == rows
    assert "| raw | 8 |" in out.stdout and "| raw | 2 |" in out.stdout
