"""scripts/clutter_protocol.sh end to end on the tiny preset (one step per training), and
scripts/clutter_report.py over what it wrote: the recipe's options reach the trainings, and
the paper's comparison is paired at the recipe's query setting (clutter scale and context)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCALED = "@clutter2+context"
LABEL = f"don-soft-clutter-d16{SCALED} - don-clutter-d16{SCALED}"


def protocol(tmp: Path, data: Path, **env: str) -> subprocess.CompletedProcess:
    settings = {"VENV": sys.prefix, "DATA": str(data), "OUT": str(tmp / "out"),
                "BENCH": str(tmp / "bench" / "keypoints.json"),
                "GRAPH": str(tmp / "graph" / "graph.npz"), "RUNS": str(tmp / "runs"),
                "LOGS": str(tmp / "logs"), "SEEDS": "0", "BASELINE_SEEDS": " ",
                "ITERATIONS": "1", "CHECKPOINT_EVERY": "1", "TRAIN_WIDTH": "64",
                "TRAIN_HEIGHT": "48", **env}
    return subprocess.run(["bash", str(ROOT / "scripts" / "clutter_protocol.sh")],
                          env={**os.environ, **settings}, capture_output=True, text=True,
                          timeout=900)


def test_the_protocol_trains_the_recipe_and_pairs_at_its_query_setting(tiny_sim, tmp_path):
    done = protocol(tmp_path, tiny_sim)
    assert done.returncode == 0, done.stdout + done.stderr
    for name in ("don-clutter-d16", "don-soft-clutter-d16"):
        card = json.loads((tmp_path / "runs" / "seed0" / name / "model.json").read_text())
        train = card["train"]
        assert (train["iterations"], train["height"], train["width"]) == (1, 48, 64)
        assert train["clutter"]["synthetic"] == 0.5 and train["clutter"]["background_margin"] == 2
        assert card["variant"] == name.removesuffix("-clutter-d16")
    metrics = json.loads((tmp_path / "out" / "seed0" / "correspondence" / "metrics.json")
                         .read_text())
    assert LABEL in metrics["paired"]["multi_object"]
    landing = json.loads((tmp_path / "out" / "seed0" / "landing" / "landing.json").read_text())
    assert LABEL in landing["paired"]

    page = tmp_path / "clutter.md"
    report = subprocess.run([sys.executable, str(ROOT / "scripts" / "clutter_report.py"),
                             "--sets", f"tiny={tmp_path / 'out'}", "--out", str(page)],
                            capture_output=True, text=True)
    assert report.returncode == 0, report.stderr
    summary = json.loads(report.stdout.strip().splitlines()[-1])
    assert set(summary["tiny"]["paired"]) == {LABEL}  # the plain pair is not run
    assert f"| {LABEL} |" in page.read_text()


def test_an_unknown_set_is_refused_before_any_work(tmp_path):
    done = protocol(tmp_path, tmp_path / "data", SET="books")
    assert done.returncode == 2 and "SET=books: expected cans-books or ycb" in done.stderr
    assert not (tmp_path / "data").exists() and not (tmp_path / "logs").exists()
