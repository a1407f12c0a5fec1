"""`cadon-viz demo`'s options, without a browser: the clutter scale reaches the app, and a bad
one is refused before anything is generated."""
from __future__ import annotations

import pytest

from cadon_viz import demo as demo_module
from cadon_viz.errors import OptionError


@pytest.mark.parametrize("bad", [0.0, -2.0, float("nan"), float("inf")])
def test_a_bad_clutter_scale_is_refused_before_the_data_is_made(tmp_path, bad):
    with pytest.raises(OptionError, match="--clutter-scale"):
        demo_module.demo(data=tmp_path / "demo", clutter_scale=bad)
    assert not (tmp_path / "demo").exists()


@pytest.mark.parametrize("given, expected",
                         [((), demo_module.DEMO_CLUTTER_SCALE), ((1.0,), 1.0), ((1.5,), 1.5)])
def test_the_demo_app_describes_clutter_at_the_given_scale(tmp_path, monkeypatch, given,
                                                          expected):
    import cadon_viz.viz.commands as commands

    seen = {}

    def fake_build_app(data, models, host, port, **kwargs):
        seen.update(kwargs)
        return "app"

    monkeypatch.setattr(commands, "build_app", fake_build_app)
    assert demo_module.start_app(tmp_path, tmp_path, "127.0.0.1", 0, *given) == "app"
    assert seen["clutter_scale"] == expected
