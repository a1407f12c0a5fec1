"""scripts/scale_steps_curve.py: figures against steps from evaluations' metrics.json."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "scale_steps_curve.py"
spec = importlib.util.spec_from_file_location("scale_steps_curve", SCRIPT)
curve = importlib.util.module_from_spec(spec)
spec.loader.exec_module(curve)


def _metrics(folder: Path, figures: dict[str, tuple[float, float]]) -> None:
    (folder / "correspondence").mkdir(parents=True)
    (folder / "correspondence" / "metrics.json").write_text(json.dumps({
        "multi_object": {n: {"under_0.05": m} for n, (m, _) in figures.items()},
        "single_object": {n: {"under_0.05": s} for n, (_, s) in figures.items()},
        "paired": {}}))


def test_points_read_steps_and_the_clutter_scale_and_skip_other_names():
    found = curve.points({"multi_object": {"don-soft:dilated-160-4000@clutter2": {
        "under_0.05": 0.3}, "don:dilated-320ft-500": {"under_0.05": 0.1}, "DAISY": {
        "under_0.05": 0.05}}})
    assert found == {("don-soft:dilated-160@clutter2", 4000): {"multi_object": 0.3}}


def test_curve_keeps_the_first_figure_of_a_method_and_means_over_seeds(tmp_path):
    _metrics(tmp_path / "s0" / "a", {"don:dilated-160-1000": (0.1, 0.4),
                                     "don:dilated-160-4000@clutter2": (0.2, 0.5)})
    _metrics(tmp_path / "s0" / "b", {"don:dilated-160-4000@clutter2": (0.9, 0.9),
                                     "don:fpn-320-3000": (0.3, 0.3)})
    _metrics(tmp_path / "s1" / "a", {"don:dilated-160-4000@clutter2": (0.4, 0.7)})
    assert curve.main(["--out", str(tmp_path / "out"), "--curves", "dilated", "--runs",
                       f"cb:0={tmp_path / 's0'}", f"cb:1={tmp_path / 's1'}"]) == 0
    table = json.loads((tmp_path / "out" / "curve.json").read_text())
    assert table["cb"]["don:dilated-160@clutter2"]["4000"] == {
        "0": {"multi_object": 0.2, "single_object": 0.5},
        "1": {"multi_object": 0.4, "single_object": 0.7}}
    assert "don:fpn-320" not in table["cb"]
    text = (tmp_path / "out" / "curve.md").read_text()
    assert "| don:dilated-160@clutter2 | 4000 | 0.200 / 0.500 | 0.400 / 0.700 | 0.300 (2) " \
           "| 0.600 |" in text
    assert (tmp_path / "out" / "curve.png").stat().st_size > 1000


def test_a_folder_without_evaluations_or_a_bad_run_is_named(tmp_path):
    with pytest.raises(SystemExit, match="no correspondence/metrics.json or"):
        curve.main(["--out", str(tmp_path / "o"), "--runs", f"cb:0={tmp_path}"])
    with pytest.raises(SystemExit, match="SET:SEED=FOLDER"):
        curve.main(["--out", str(tmp_path / "o"), "--runs", "cb0"])


def test_a_run_may_name_one_evaluation_and_again_another(tmp_path):
    _metrics(tmp_path / "s2" / "new", {"don:dilated-160-4000@clutter2": (0.25, 0.5)})
    _metrics(tmp_path / "s2" / "old", {"don:dilated-160-1000@clutter2": (0.1, 0.4)})
    _metrics(tmp_path / "s3", {"don:dilated-160-1000@clutter2": (0.2, 0.3)})
    assert curve.main(["--out", str(tmp_path / "out"), "--runs",
                       f"cb:2={tmp_path / 's2' / 'new'}", f"cb:3={tmp_path / 's3'}",
                       f"cb:3={tmp_path / 's2'}"]) == 0
    table = json.loads((tmp_path / "out" / "curve.json").read_text())
    assert table["cb"]["don:dilated-160@clutter2"]["4000"] == {
        "2": {"multi_object": 0.25, "single_object": 0.5},
        "3": {"multi_object": 0.25, "single_object": 0.5}}
    assert table["cb"]["don:dilated-160@clutter2"]["1000"] == {  # s2/old is not seed 2's
        "3": {"multi_object": 0.2, "single_object": 0.3}}
