"""The Python example of docs/api.md runs as written (paths pointed at test data)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

from cadon_viz.model.network import NetworkConfig
from cadon_viz.train.config import TrainConfig
from cadon_viz.train.loop import run_training

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_click_to_grasp_example_runs(tiny_sim, tmp_path, capsys):
    code = re.search(r"```python\n(.*?)```", (DOCS / "api.md").read_text(), re.S).group(1)
    run = run_training(tiny_sim, tmp_path / "run", "don", TrainConfig(
        iterations=1, network=NetworkConfig(backbone="resnet18", imagenet=False)),
        progress=False)
    model = tmp_path / "don_soft_demo.safetensors"
    shutil.copy(run.model_path.with_suffix(".safetensors"), model)
    shutil.copy(run.model_path.with_suffix(".json"), model.with_suffix(".json"))
    code = code.replace('"data/demo"', repr(str(tiny_sim)))
    code = code.replace('"checkpoints/don_soft_demo.safetensors"', repr(str(model)))
    exec(compile(code, str(DOCS / "api.md"), "exec"), {})
    out = capsys.readouterr().out
    assert re.search(r"clicked \(\d+, \d+\) -> match \(\d+, \d+\)", out)
    assert "grasp point (world, metres): [" in out
