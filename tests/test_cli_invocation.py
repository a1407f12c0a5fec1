"""The command line a result records (command.txt) is the one that ran, whether the command
came through the ``cadon-viz`` entry point or ``python -m cadon_viz.cli``."""
from __future__ import annotations

import runpy
import sys

import pytest

from cadon_viz import cli


def test_the_entry_point_records_its_command_line(monkeypatch):
    monkeypatch.setattr(cli, "_run", lambda table, prog, args: cli.invocation())
    assert cli.main(["eval", "landing", "data x"]) == "cadon-viz eval landing 'data x'"


# runpy warns that it runs a module already imported: that second copy is the case tested
@pytest.mark.filterwarnings("ignore:'cadon_viz.cli' found in sys.modules:RuntimeWarning")
def test_python_dash_m_records_the_command_line_where_the_commands_read_it(monkeypatch):
    seen = []
    monkeypatch.setattr(cli, "_run", lambda table, prog, args: seen.append(cli.invocation()))
    monkeypatch.setattr(sys, "argv", ["cadon_viz/cli.py", "eval", "correspondence", "--out", "r"])
    runpy.run_module("cadon_viz.cli", run_name="__main__")
    assert seen == ["cadon-viz eval correspondence --out r"]
