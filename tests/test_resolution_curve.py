"""scripts/resolution_curve.py: checkpoints put at the wall time their run took to reach them."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "resolution_curve.py"


def row(fraction: float) -> dict:
    return {"under_0.05": fraction, "ci95": {"under_0.05": [fraction - 0.02, fraction + 0.03]}}


def test_points_are_placed_at_steps_times_seconds_per_step_and_sorted(tmp_path):
    metrics = {kind: {"don:fpn-320-1500": row(0.3), "don:fpn-320-500": row(0.1),
                      "don:dilated-160-1000": row(0.2), "DAISY": row(0.05)}
               for kind in ("single_object", "multi_object")}
    (tmp_path / "m.json").write_text(json.dumps(metrics))
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "--metrics", f"cb={tmp_path / 'm.json'}",
         "--seconds", "don:fpn-320=0.3", "don:dilated-160=0.2", "--out",
         str(tmp_path / "c.png")], capture_output=True, text=True, check=True)
    record = json.loads(out.stdout.strip().splitlines()[-1])
    fpn = record["cb"]["multi_object"]["don:fpn-320"]
    assert [p[1] for p in fpn] == [500, 1500]
    assert fpn[0][0] == 500 * 0.3 and fpn[1][2] == 0.3 and fpn[1][3:] == pytest.approx([0.28, 0.33])
    assert record["cb"]["single_object"]["don:dilated-160"][0][0] == 1000 * 0.2
    assert "DAISY" not in json.dumps(record)  # no step in its name, no series
    assert (tmp_path / "c.png").stat().st_size > 0


def test_a_malformed_seconds_item_is_refused_by_name(tmp_path):
    out = subprocess.run([sys.executable, str(SCRIPT), "--metrics", "cb=x.json",
                          "--seconds", "don:fpn-320"], capture_output=True, text=True)
    assert out.returncode != 0 and "don:fpn-320" in out.stderr + out.stdout


def test_a_missing_metrics_file_is_named():
    out = subprocess.run([sys.executable, str(SCRIPT), "--metrics", "cb=nowhere/m.json",
                          "--seconds", "don:fpn-320=0.3"], capture_output=True, text=True)
    assert out.returncode != 0 and "nowhere/m.json: no such metrics.json" in out.stderr
