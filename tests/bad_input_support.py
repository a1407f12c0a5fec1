"""Helpers of the bad-input tests: run a command line, a read-only folder, a small model."""

from __future__ import annotations

import errno
import json
import os
import tempfile
from pathlib import Path

import pytest

from cadon_viz.cli import main


def run_cli(capsys, *args: str, entry=main) -> tuple[int, str]:
    """Runs ``cadon-viz ARGS`` in-process: its exit status and everything it printed.

    Fails the test if a Python traceback, or an exception instead of an exit, gets out.
    """
    with pytest.raises(SystemExit) as e:
        entry([str(a) for a in args])
    captured = capsys.readouterr()
    text = captured.out + captured.err
    assert "Traceback" not in text, text
    return e.value.code, text


def error_line(text: str) -> str:
    """The one ``ERROR ...`` line a failing command printed (fails unless exactly one)."""
    lines = [line for line in text.splitlines() if line.startswith("ERROR ")]
    assert len(lines) == 1, text
    return lines[0]


def read_only(folder: Path, monkeypatch) -> Path:
    """Makes ``folder`` refuse new files, as a read-only mount would; returns it.

    Permission bits do that for a normal user; root writes through them, so for root a
    temporary file asked for inside the folder fails with EACCES as well (every writer of
    the package, and its up-front check, creates files through ``tempfile.mkstemp``).
    """
    folder.mkdir(parents=True, exist_ok=True)
    folder.chmod(0o555)
    if os.geteuid() == 0:
        real, refused = tempfile.mkstemp, folder.resolve()

        def refusing(*args, dir=None, **kwargs):
            if dir is not None and Path(dir).resolve().is_relative_to(refused):
                raise PermissionError(errno.EACCES, "Permission denied", str(dir))
            return real(*args, dir=dir, **kwargs)

        monkeypatch.setattr(tempfile, "mkstemp", refusing)
    return folder


def small_checkpoint(stem: Path, descriptor_dim: int = 3) -> Path:
    """An untrained resnet18 checkpoint (weights + record) at ``stem``; returns the JSON."""
    import torch

    from cadon_viz.model.checkpoint import save_checkpoint
    from cadon_viz.model.network import DenseObjectNet, NetworkConfig

    config = NetworkConfig(backbone="resnet18", descriptor_dim=descriptor_dim, imagenet=False)
    torch.manual_seed(0)
    network = DenseObjectNet(config)
    meta = {"step": 1, "variant": "don", "network": {"backbone": "resnet18",
                                                     "descriptor_dim": descriptor_dim}}
    return save_checkpoint(stem, network.state_dict(), meta)


def edit_json(path: Path, fn) -> None:
    data = json.loads(path.read_text())
    fn(data)
    path.write_text(json.dumps(data))


def sphere_benchmark(root: Path, scene: str = "s", width: int = 48, height: int = 36,
                     frame: int = 0, u: float = 10.0, v: float = 10.0) -> dict:
    """A one-image keypoints.json body over a sphere scene of ``root``."""
    return {
        "schema_version": 1,
        "categories": [{"id": 1, "name": "sphere", "keypoints": ["north"]}],
        "images": [{"id": 1, "scene": scene, "frame": frame,
                    "file": f"{scene}/processed/images/{frame:06d}_rgb.png",
                    "width": width, "height": height, "kind": "single_object"}],
        "instances": [{"id": 1, "image": 1, "category": 1, "object_id": 1}],
        "keypoints": [{"instance": 1, "name": "north", "u": u, "v": v, "visibility": 2}],
        "provenance": {"annotator": "test"},
        "dataset": str(root),
    }
