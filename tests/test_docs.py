"""The Python example of docs/api.md runs as written (paths pointed at test data)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_click_to_grasp_example_runs(tiny_sim, tiny_don, tmp_path, capsys):
    code = re.search(r"```python\n(.*?)```", (DOCS / "api.md").read_text(), re.S).group(1)
    model = tmp_path / "don_soft_demo.safetensors"
    shutil.copy(tiny_don / "model.safetensors", model)
    shutil.copy(tiny_don / "model.json", model.with_suffix(".json"))
    code = code.replace('"data/demo"', repr(str(tiny_sim)))
    code = code.replace('"checkpoints/don_soft_demo.safetensors"', repr(str(model)))
    exec(compile(code, str(DOCS / "api.md"), "exec"), {})
    out = capsys.readouterr().out
    assert re.search(r"clicked \(\d+, \d+\) -> match \(\d+, \d+\)", out)
    assert "grasp point (world, metres): [" in out
