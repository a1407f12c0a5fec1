"""scripts/demo_click.py on the tiny preset: the screenshot's click with each search."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

from cadon_viz.data import Dataset
from cadon_viz.eval.landing_rates import OUTCOMES

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "demo_click.py"
spec = importlib.util.spec_from_file_location("demo_click", SCRIPT)
demo_click = importlib.util.module_from_spec(spec)
spec.loader.exec_module(demo_click)


def test_the_click_lands_somewhere_for_every_model_search_and_target(tiny_sim, tiny_don,
                                                                     capsys):
    demo_click.main(tiny_sim, [tiny_don], radii=(0.0175,))
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    ds = Dataset.open(tiny_sim)
    source, targets = demo_click.screenshot_frames(ds)
    assert ds.scene(source[0]).meta.kind != "multi_object"
    assert all(ds.scene(t[0]).meta.kind == "multi_object" for t in targets)
    assert result["targets"] == [list(t) for t in targets] and len(targets) == 2
    assert set(result["landed"]) == {"don@clutter2, plain", "don@clutter2, context W 4, r 0.0175"}
    for landed in result["landed"].values():
        assert len(landed) == 2 and set(landed) <= set(OUTCOMES)
