"""Pairing methods scored by different evaluations: the kept per-pair and per-click files,
and `cadon-viz eval pair` against the differences each evaluation takes within one run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cadon_viz.cli import main
from cadon_viz.errors import UserError
from cadon_viz.eval.outcomes import (
    ERRORS_FILE,
    LANDING_FILE,
    Scored,
    load_scored,
    save_scored,
)
from cadon_viz.eval.pair_runs import parse_named


def run(*argv: str) -> None:
    with pytest.raises(SystemExit) as e:
        main(list(argv))
    assert e.value.code == 0


@pytest.fixture(scope="module")
def runs(tiny_sim, tiny_don, tmp_path_factory):
    """One evaluation of a model beside DAISY (DAISY the reference), one of DAISY alone."""
    root = tmp_path_factory.mktemp("pair")
    run("benchmark", str(tiny_sim), "--out", str(root / "keypoints.json"),
        "--frames-per-scene", "8")  # 9 multi-object pairs (tiny has no held-out sequence)
    for name, models in (("both", ["--models", str(tiny_don), "--reference", "DAISY"]),
                         ("daisy", [])):
        run("eval", "correspondence", "--benchmark", str(root / "keypoints.json"), "--daisy",
            "--max-pairs", "40", "--out", str(root / name / "c"), *models)
        run("eval", "landing", str(tiny_sim), "--daisy", "--frames-per-scene", "2",
            "--clicks-per-frame", "3", "--out", str(root / name / "l"), *models)
    return root


def pair_json(capsys, *argv: str) -> dict:
    capsys.readouterr()
    run("eval", "pair", *argv)
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_a_model_paired_across_runs_repeats_the_in_run_differences(runs, capsys):
    metrics = json.loads((runs / "both" / "c" / "metrics.json").read_text())
    paired = pair_json(capsys, "--reference", f"DAISY={runs / 'daisy' / 'c'}",
                       "--models", f"don={runs / 'both' / 'c'}")
    assert set(paired) == {"don - DAISY"} and set(paired["don - DAISY"]) == {"multi_object"}
    stats = paired["don - DAISY"]["multi_object"]
    in_run = metrics["paired"]["multi_object"]["don - DAISY"]
    assert {"under_0.05", "median", "auc_0.10"} <= set(stats)
    interval = ("difference", "low", "high")
    assert {k: in_run[k] for k in stats} == {  # same figures, same bootstrap
        k: {f: v[f] for f in interval} for k, v in stats.items()}
    for name, figure in stats.items():  # each method's own figure beside the difference
        assert figure["reference"] == metrics["multi_object"]["DAISY"][name]
        assert figure["model"] == metrics["multi_object"]["don"][name]
    assert stats["median"]["difference"] != 0 and stats["median"]["low"] < stats["median"][
        "high"]  # a difference with an interval, not two zeros

    landing = json.loads((runs / "both" / "l" / "landing.json").read_text())
    paired = pair_json(capsys, "--reference", f"DAISY={runs / 'daisy' / 'l'}",
                       "--models", f"don={runs / 'both' / 'l'}", "--out",
                       str(runs / "paired.json"))
    clicks = paired["don - DAISY"]
    tables = {"clicks": landing, "clicks_above_table": landing["splits"]["depth_foreground"],
              "clicks_object_pixels": landing["splits"]["object_pixels"]}
    for part, table in tables.items():
        figure = clicks[part]["category"]
        assert {f: figure[f] for f in interval} == table["paired"]["don - DAISY"]
        assert figure["reference"] == pytest.approx(table["models"]["DAISY"]["category"])
        assert figure["model"] == pytest.approx(table["models"]["don"]["category"])
    assert any(clicks[part]["category"]["difference"] != 0 for part in clicks)
    assert json.loads((runs / "paired.json").read_text()) == paired


def test_other_pairs_or_clicks_are_refused(runs, tiny_sim, capsys):
    run("eval", "landing", str(tiny_sim), "--daisy", "--frames-per-scene", "2",
        "--clicks-per-frame", "3", "--seed", "1", "--out", str(runs / "seed1"))
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main(["eval", "pair", "--reference", f"DAISY={runs / 'seed1'}",
              "--models", f"don={runs / 'both' / 'l'}"])
    out = capsys.readouterr().out
    assert e.value.code == 1 and "other pairs or clicks" in out and str(runs / "both") in out


def test_a_missing_method_or_file_is_named(runs, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["eval", "pair", "--reference", f"DAISY={runs / 'daisy' / 'c'}",
              "--models", f"nothing={runs / 'both' / 'c'}"])
    out = capsys.readouterr().out
    assert e.value.code == 1 and "'nothing'" in out and "don" in out and "DAISY" in out
    with pytest.raises(SystemExit) as e:
        main(["eval", "pair", "--reference", f"DAISY={tmp_path}", "--models", "don=x"])
    assert e.value.code == 1 and str(tmp_path) in capsys.readouterr().out
    with pytest.raises(SystemExit) as e:  # a correspondence run and a landing run share no part
        main(["eval", "pair", "--reference", f"DAISY={runs / 'daisy' / 'c'}",
              "--models", f"don={runs / 'both' / 'l'}"])
    assert e.value.code == 1 and "no common part" in capsys.readouterr().out


def test_the_evaluations_keep_their_files(runs):
    errors = load_scored(runs / "both" / "c" / ERRORS_FILE)
    assert errors.what == "correspondence" and set(errors.arrays["multi_object"]) == {
        "don", "DAISY"}
    assert errors.extra["multi_object"]["clusters"].shape == errors.arrays[
        "multi_object"]["don"].shape
    outcomes = load_scored(runs / "both" / "l" / LANDING_FILE)
    assert set(outcomes.keys) >= {"clicks", "clicks_above_table"}
    assert outcomes.arrays["clicks"]["don"].ndim == 2  # clicks x clutter frames


@pytest.mark.parametrize("spec", ["don", "=folder", "don="])
def test_a_spec_without_name_and_folder_is_refused(spec):
    with pytest.raises(UserError, match="NAME=FOLDER"):
        parse_named(spec)


def test_a_name_may_hold_colons_and_at_signs():
    assert parse_named("don-soft:sw3@clutter2+context=a=b") == (
        "don-soft:sw3@clutter2+context", Path("a=b"))


def test_saved_results_round_trip_and_a_bad_file_is_named(tmp_path):
    scored = Scored("landing", {"clicks": "k"}, {"clicks": {"a:b@c": np.arange(6).reshape(2, 3)}},
                    {"clicks": {"training": np.array([True, False])}})
    save_scored(tmp_path / "o.npz", scored)
    back = load_scored(tmp_path / "o.npz")
    assert back.keys == {"clicks": "k"} and back.what == "landing"
    np.testing.assert_array_equal(back.arrays["clicks"]["a:b@c"], np.arange(6).reshape(2, 3))
    np.testing.assert_array_equal(back.extra["clicks"]["training"], [True, False])
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(UserError, match="bad.npz"):
        load_scored(tmp_path / "bad.npz")
    with pytest.raises(UserError, match="no such file"):
        load_scored(tmp_path / "missing.npz")


def test_pairing_loads_no_network_code():
    """`eval pair` reads saved files only: its command table and the pairing code stay free
    of torch, so pairing takes about a second, not the seconds torch takes to load."""
    import subprocess
    import sys

    code = ("import sys; import cadon_viz.eval.commands, cadon_viz.eval.pair_runs; "
            "print(sorted(m for m in ('torch', 'open3d', 'viser') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"
