"""scripts/paired_rows.py: the per-seed paired rows and the spread over seeds it prints."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "paired_rows.py"
LABEL = "new - ref"


def write_metrics(folder: Path, multi: tuple[float, float], single: tuple[float, float]) -> None:
    metrics: dict = {"paired": {}}
    for kind, (ref, new) in (("multi_object", multi), ("single_object", single)):
        metrics[kind] = {"ref": {"under_0.05": ref}, "new": {"under_0.05": new}}
        d = new - ref
        metrics["paired"][kind] = {LABEL: {"under_0.05": {
            "difference": d, "low": d - 0.01, "high": d + 0.01}}}
    folder.mkdir(parents=True)
    (folder / "metrics.json").write_text(json.dumps(metrics))


def write_landing(folder: Path, plain: tuple[float, float], above: tuple[float, float]) -> None:
    def table(ref: float, new: float) -> dict:
        d = new - ref
        return {"models": {"ref": {"category": ref}, "new": {"category": new}},
                "paired": {LABEL: {"difference": d, "low": d - 0.02, "high": d + 0.02}}}

    folder.mkdir(parents=True)
    landing = {**table(*plain), "splits": {"depth_foreground": table(*above)}}
    (folder / "landing.json").write_text(json.dumps(landing))


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True)


def test_rows_and_spread_over_seeds(tmp_path):
    write_metrics(tmp_path / "s0", (0.10, 0.14), (0.40, 0.41))
    write_metrics(tmp_path / "s1", (0.10, 0.12), (0.40, 0.39))
    write_metrics(tmp_path / "y0", (0.20, 0.19), (0.70, 0.80))
    out = run("--label", LABEL, "--runs", f"a:0={tmp_path / 's0'}", f"a:1={tmp_path / 's1'}",
              f"b:0={tmp_path / 'y0'}")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert "| a, 0 | 0.100 -> 0.140 | +0.040 [+0.030, +0.050] |" in lines[2]
    summary = json.loads(lines[-1])["over_seeds"]
    assert summary["a"]["multi_object"]["mean"] == pytest.approx(0.03)
    assert summary["a"]["multi_object"]["std"] == pytest.approx(0.01 * 2**0.5)
    assert "b" not in summary  # one seed: no spread
    assert any(line.startswith("| a, seeds 0, 1 |") for line in lines)


def test_landing_columns_only_where_every_run_has_them(tmp_path):
    write_metrics(tmp_path / "s0", (0.10, 0.14), (0.40, 0.41))
    write_landing(tmp_path / "l0", (0.40, 0.45), (0.50, 0.60))
    out = run("--label", LABEL, "--runs", f"a:0={tmp_path / 's0'},{tmp_path / 'l0'}")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert "clicks on the category" in lines[0] and "above the table" in lines[0]
    assert "| 0.400 -> 0.450 | +0.050 [+0.030, +0.070] | 0.500 -> 0.600 | +0.100" in lines[2]
    write_metrics(tmp_path / "s1", (0.10, 0.12), (0.40, 0.39))
    out = run("--label", LABEL, "--runs", f"a:0={tmp_path / 's0'},{tmp_path / 'l0'}",
              f"a:1={tmp_path / 's1'}")
    assert out.returncode == 0 and "clicks" not in out.stdout.splitlines()[0]
    out = run("--label", LABEL, "--runs", f"a:0={tmp_path / 's0'},{tmp_path / 'none'}")
    assert out.returncode != 0 and "none/landing.json: no landing.json" in out.stderr


def test_a_landing_without_the_pair_above_the_table_keeps_its_clicks(tmp_path):
    write_metrics(tmp_path / "s0", (0.10, 0.14), (0.40, 0.41))
    write_landing(tmp_path / "l0", (0.40, 0.45), (0.50, 0.60))
    landing = json.loads((tmp_path / "l0" / "landing.json").read_text())
    landing["splits"]["depth_foreground"]["paired"] = {}
    (tmp_path / "l0" / "landing.json").write_text(json.dumps(landing))
    out = run("--label", LABEL, "--runs", f"a:0={tmp_path / 's0'},{tmp_path / 'l0'}")
    assert out.returncode == 0, out.stderr
    header = out.stdout.splitlines()[0]
    assert "clicks on the category" in header and "above the table" not in header


def test_missing_metrics_or_label_name_the_file(tmp_path):
    out = run("--label", LABEL, "--runs", f"a:0={tmp_path / 'none'}")
    assert out.returncode != 0 and "none/metrics.json: no metrics.json" in out.stderr
    write_metrics(tmp_path / "s0", (0.1, 0.2), (0.3, 0.4))
    out = run("--label", "other - ref", "--runs", f"a:0={tmp_path / 's0'}")
    assert out.returncode != 0 and "no paired 'other - ref'" in out.stderr
    out = run("--label", LABEL, "--runs", "a=x")
    assert out.returncode != 0 and "expected SET:SEED=FOLDER[,LANDING]" in out.stderr


def test_a_run_paired_by_eval_pair_gives_the_same_row(tmp_path):
    """Models evaluated apart are read from `cadon-viz eval pair` outputs: the same row as
    the metrics.json and landing.json of one evaluation would give."""
    write_metrics(tmp_path / "s0", (0.10, 0.14), (0.40, 0.41))
    write_landing(tmp_path / "l0", (0.40, 0.45), (0.50, 0.60))
    together = run("--label", LABEL, "--runs", f"a:0={tmp_path / 's0'},{tmp_path / 'l0'}")

    def figure(ref: float, new: float, spread: float) -> dict:
        d = new - ref
        return {"difference": d, "low": d - spread, "high": d + spread, "reference": ref,
                "model": new}

    corr = {LABEL: {"multi_object": {"under_0.05": figure(0.10, 0.14, 0.01),
                                     "median": figure(0.2, 0.1, 0.01)},
                    "single_object": {"under_0.05": figure(0.40, 0.41, 0.01)}}}
    land = {LABEL: {"clicks": {"category": figure(0.40, 0.45, 0.02)},
                    "clicks_above_table": {"category": figure(0.50, 0.60, 0.02)}}}
    (tmp_path / "pc.json").write_text(json.dumps(corr))
    (tmp_path / "pl.json").write_text(json.dumps(land))
    apart = run("--label", LABEL, "--runs", f"a:0={tmp_path / 'pc.json'},{tmp_path / 'pl.json'}")
    assert apart.returncode == 0, apart.stderr
    assert apart.stdout.splitlines()[:3] == together.stdout.splitlines()[:3]
    out = run("--label", "other - ref", "--runs", f"a:0={tmp_path / 'pc.json'}")
    assert out.returncode != 0 and "pc.json: no paired 'other - ref' (it pairs new - ref)" in \
        out.stderr
