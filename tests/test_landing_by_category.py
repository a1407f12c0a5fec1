"""scripts/landing_by_category.py: the per-category rows of saved landing outcomes, across
evaluations, equal to the ones `eval landing` writes itself."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from cadon_viz.cli import main

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "landing_by_category.py"
SAMPLE = ("--frames-per-scene", "2", "--clicks-per-frame", "3")


@pytest.fixture(scope="module")
def landings(tiny_sim, tiny_don, tmp_path_factory):
    """`eval landing` of the one-step DON beside DAISY, and of DAISY alone."""
    root = tmp_path_factory.mktemp("by_category")
    for name, models in (("both", ["--models", str(tiny_don), "--reference", "DAISY"]),
                         ("daisy", [])):
        with pytest.raises(SystemExit) as e:
            main(["eval", "landing", str(tiny_sim), "--daisy", *SAMPLE, "--out",
                  str(root / name), *models])
        assert e.value.code == 0
    return root


def by_category(tiny_sim: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), "--dataset", str(tiny_sim), *args],
                          capture_output=True, text=True)


def test_rows_from_two_evaluations_repeat_the_evaluations_own(tiny_sim, landings, tmp_path):
    own = json.loads((landings / "both" / "landing.json").read_text())["splits"]
    expected = {k: v for k, v in own.items() if k.startswith("category_")}
    assert len(expected) == 2  # the tiny preset's can and mug
    out = tmp_path / "rows.json"
    done = by_category(tiny_sim, *SAMPLE, "--models", f"DAISY={landings / 'daisy'}",
                       f"don={landings / 'both'}", "--reference", "DAISY", "--out", str(out))
    assert done.returncode == 0, done.stderr
    rows = json.loads(out.read_text())
    assert rows == json.loads(done.stdout.strip().splitlines()[-1])
    assert set(rows) == set(expected)
    for key, row in rows.items():  # DAISY from the other file: the same figures and pairs
        assert row["clicks"] == expected[key]["clicks"]
        for name in ("DAISY", "don"):
            assert row["models"][name] == expected[key]["models"][name]
        assert row["paired"] == expected[key]["paired"]
    assert "| clicked category: can | don |" in done.stdout


def test_other_clicks_or_an_unknown_model_are_refused(tiny_sim, landings):
    done = by_category(tiny_sim, "--models", f"don={landings / 'both'}")  # default sample
    assert done.returncode != 0 and "scored other clicks than these settings draw" in done.stderr
    done = by_category(tiny_sim, *SAMPLE, "--models", f"dino={landings / 'both'}")
    assert done.returncode != 0 and "scores no model 'dino'; it scores" in done.stderr
