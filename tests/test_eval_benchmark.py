"""`cadon-viz benchmark` on simulated data: the keypoints agree with the ground truth."""

import json

import numpy as np
import pytest

from cadon_viz.cli import main
from cadon_viz.data import Dataset
from cadon_viz.data.keypoints import VISIBLE, load_keypoints
from cadon_viz.eval.benchmark import build_benchmark, read_sim_keypoints
from cadon_viz.eval.pairs import evaluation_pairs
from cadon_viz.geometry import sample_image


def test_benchmark_keypoints_sit_on_their_canonical_points(tiny_sim):
    dataset = Dataset.open(tiny_sim)
    content = build_benchmark(dataset, frames_per_scene=2)
    assert {c.name for c in content.categories} == {"can", "mug"}
    assert content.provenance.annotator == "simulation"
    checked = 0
    errs = []
    for k in content.keypoints:
        if k.visibility != VISIBLE:
            continue
        inst = content.instance(k.instance)
        image = content.image(inst.image)
        scene = dataset.scene(image.scene)
        frame = scene.frame(image.frame)
        canon_at = sample_image(frame.canonical(), np.array([k.u, k.v]))
        cat = content.category(inst.category).name
        expected = np.array(read_sim_keypoints(scene)["categories"][cat][k.name])
        assert sample_image(frame.instance_mask(), np.array([k.u, k.v])) == inst.object_id
        errs.append(np.linalg.norm(canon_at - expected))
        checked += 1
    assert checked >= 5
    # objects are 15-30 px across at 64x48, so one pixel is about 0.1 canonical units
    assert max(errs) < 0.3, sorted(errs)


def test_benchmark_command_writes_a_valid_file_with_pairs(tiny_sim, tmp_path, capsys):
    out = tmp_path / "keypoints.json"
    with pytest.raises(SystemExit) as e:
        main(["benchmark", str(tiny_sim), "--out", str(out)])
    assert e.value.code == 0
    content = load_keypoints(out)
    assert content.dataset == str(tiny_sim.resolve())
    pairs = evaluation_pairs(content, "multi_object")
    assert pairs and {p.category for p in pairs} <= {"can", "mug"}
    assert "multi-object evaluation pairs" in capsys.readouterr().out


def test_benchmark_refuses_data_without_ground_truth(tmp_path, capsys):
    from cadon_viz.testing import write_sphere_scene

    write_sphere_scene(tmp_path / "ds" / "s", n_frames=1)
    with pytest.raises(SystemExit) as e:
        main(["benchmark", str(tmp_path / "ds"), "--out", str(tmp_path / "k.json")])
    assert e.value.code == 1 and "simulated keypoints" in capsys.readouterr().out


def test_protocol_to_report_quotes_each_command(tiny_sim, tmp_path):
    bench = tmp_path / "keypoints.json"
    results = tmp_path / "results"
    for args in (["benchmark", str(tiny_sim), "--out", str(bench)],
                 ["eval", "correspondence", "--benchmark", str(bench), "--daisy",
                  "--max-pairs", "6", "--out", str(results / "tiny")]):
        with pytest.raises(SystemExit) as e:
            main(args)
        assert e.value.code == 0
    (results / "notes.md").write_text("Scaled-down run for the test.")
    report = tmp_path / "docs" / "report.md"
    with pytest.raises(SystemExit) as e:
        main(["report", "--results", str(results), "--out", str(report)])
    assert e.value.code == 0
    text = report.read_text()
    assert "Scaled-down run for the test." in text
    assert f"cadon-viz eval correspondence --benchmark {bench} --daisy" in text
    assert "| DAISY | 6 |" in text and (report.parent / "tiny_cdf.png").is_file()
    metrics = json.loads((results / "tiny" / "metrics.json").read_text())
    lo, hi = metrics["multi_object"]["DAISY"]["ci95"]["under_0.05"]
    assert lo <= metrics["multi_object"]["DAISY"]["under_0.05"] <= hi
    assert "95% bootstrap intervals resampling the query keypoints" in text
    assert "paired" in metrics  # empty here: DAISY alone has no reference to pair with
    with pytest.raises(SystemExit) as e:
        main(["report", "--results", str(tmp_path / "none"), "--out", str(report)])
    assert e.value.code == 1
