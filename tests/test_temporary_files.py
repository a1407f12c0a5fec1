"""The suite's temporary files stay inside pytest's folder (conftest.py), so that the
processes the tests kill leave nothing in /tmp and a passing run leaves nothing at all."""
import os
import subprocess
import sys
import tempfile
from pathlib import Path


def test_tempfile_and_subprocesses_write_into_pytests_folder(tmp_path_factory):
    base = Path(tmp_path_factory.getbasetemp()).resolve()
    assert Path(tempfile.gettempdir()).resolve().is_relative_to(base)
    child = subprocess.run([sys.executable, "-c", "import tempfile; print(tempfile.gettempdir())"],
                           capture_output=True, text=True, check=True, env=os.environ)
    assert Path(child.stdout.strip()).resolve().is_relative_to(base)
