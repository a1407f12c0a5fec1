"""What a user may get wrong with the simulator and the servers (see test_bad_inputs.py)."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from bad_input_support import error_line, run_cli

from cadon_viz.data import layout
from cadon_viz.data.files import atomic_write_yaml
from cadon_viz.errors import OptionError
from cadon_viz.sim import settings
from cadon_viz.testing import write_sphere_scene
from cadon_viz.viz.address_check import check_listen


@pytest.fixture
def sim_copy(tiny_sim, tmp_path):
    """A copy of the session's tiny simulated dataset, free to change."""
    return Path(shutil.copytree(tiny_sim, tmp_path / "tiny"))


def _snapshot(root: Path) -> dict[str, float]:
    return {str(p): p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file()}


# --------------------------------------------------------------------------- generate


@pytest.mark.parametrize("args, words", [
    (["--seed", "1"], "seed 0 (now 1)"),
    (["--width", "80"], "width 64 (now 80)"),
])
def test_generate_refuses_a_folder_made_with_other_settings(capsys, sim_copy, args, words):
    before = _snapshot(sim_copy)
    code, text = run_cli(capsys, "generate", "--out", sim_copy, "--preset", "tiny", *args)
    line = error_line(text)
    assert code == 1 and f"--out {sim_copy}" in line and words in line and "--force" in line
    assert _snapshot(sim_copy) == before


def test_force_replaces_only_the_scenes_made_with_other_settings(tmp_path):
    wanted = {"preset": "tiny", "seed": 1, "width": 64, "height": 48}
    for name, seed in (("old", 0), ("same", 1)):
        meta = {"ground_truth": {"generator": {**wanted, "seed": seed}}}
        (tmp_path / name).mkdir()
        atomic_write_yaml(layout.scene_meta_path(tmp_path / name), meta)
    (tmp_path / "own").mkdir()  # a scene the generator did not make is left alone
    with pytest.raises(OptionError, match=r"old: seed 0 \(now 1\)"):
        settings.check_or_replace(tmp_path, wanted, force=False)
    assert settings.check_or_replace(tmp_path, wanted, force=True) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["own", "same"]


def test_generate_counts_the_frames_it_made(capsys, sim_copy):
    scene = sim_copy / "seq_000_can_01"
    poses = yaml.safe_load(layout.pose_data_path(scene).read_text())
    del poses[max(poses)]  # as if killed before the last frame was committed
    layout.pose_data_path(scene).write_text(yaml.safe_dump(poses))
    code, text = run_cli(capsys, "generate", "--out", sim_copy, "--preset", "tiny",
                         "--workers", "0")
    assert code == 0 and "generated 1 new frame(s); 8 frame(s) in 3 scene(s)" in text, text
    code, text = run_cli(capsys, "generate", "--out", sim_copy, "--preset", "tiny",
                         "--workers", "0")
    assert code == 0 and "generated 0 new frame(s)" in text


def test_generate_workers_out_of_range(capsys, tmp_path):
    code, text = run_cli(capsys, "generate", "--out", tmp_path / "g", "--workers", "-1")
    assert code == 1 and "--workers: must be at least 0, got -1" in error_line(text)


def _generate_until(out: Path, stop) -> subprocess.CompletedProcess:
    """Runs `cadon-viz generate` (cans-books preset at 160x120: 1,012 frames, so the stop
    lands mid-run even on a loaded machine; one worker) in its own process group and calls
    ``stop(process)`` once its third scene has begun."""
    process = subprocess.Popen(
        [sys.executable, "-m", "cadon_viz.cli", "generate", "--out", str(out), "--preset",
         "cans-books", "--width", "160", "--height", "120"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        # as a shell starts it: an ignored SIGINT would be inherited (a library loaded by an
        # earlier test of the session may leave it ignored in this process)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120

    def scenes_begun() -> int:
        return sum(1 for p in out.glob("seq_*") if p.is_dir()) if out.is_dir() else 0

    while scenes_begun() < 3 and process.poll() is None:
        assert time.monotonic() < deadline, "generate did not reach its third scene"
        time.sleep(0.05)
    assert process.poll() is None, "generate ended before it could be stopped"
    stop(process)
    stdout, stderr = process.communicate(timeout=60)  # until the workers are gone too
    return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)


def test_ctrl_c_of_generate_is_quiet_and_says_how_to_resume(tmp_path):
    # Ctrl+C in a terminal signals the whole process group: the workers as well
    done = _generate_until(tmp_path / "g", lambda p: os.killpg(p.pid, signal.SIGINT))
    assert done.returncode == 130, done.stderr[-2000:]
    assert "Traceback" not in done.stderr and "KeyboardInterrupt" not in done.stderr
    assert "run the same command again to resume" in done.stderr


def test_killed_generate_leaves_no_worker_traceback(tmp_path):
    done = _generate_until(tmp_path / "g", lambda p: p.kill())
    assert done.returncode == -signal.SIGKILL
    assert "Traceback" not in done.stderr, done.stderr[-2000:]


# --------------------------------------------------------------------------- servers


@pytest.fixture
def taken_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield s.getsockname()[1]


def test_listen_check_names_the_option(taken_port):
    with pytest.raises(OptionError, match=f"--port: {taken_port} is already in use"):
        check_listen("127.0.0.1", taken_port)
    with pytest.raises(OptionError, match="--port: 70000 is not a TCP port"):
        check_listen("127.0.0.1", 70000)
    with pytest.raises(OptionError, match="--host: 192.0.2.1 is not an address of this"):
        check_listen("192.0.2.1", 8080)  # TEST-NET-1: never a local address
    with pytest.raises(OptionError, match="--host: 'no-such-host.invalid'"):
        check_listen("no-such-host.invalid", 8080)


@pytest.mark.parametrize("args, words", [
    (["--port", "70000"], "--port: 70000 is not a TCP port"),
    (["--port", "0"], "--port: 0 is not a TCP port"),
    (["--host", "192.0.2.1"], "--host: 192.0.2.1 is not an address of this machine"),
])
def test_serve_refuses_a_bad_port_or_host(capsys, tmp_path, args, words):
    write_sphere_scene(tmp_path / "ds" / "s", n_frames=2, width=48, height=36)
    code, text = run_cli(capsys, "serve", tmp_path / "ds", *args)
    assert code == 1 and words in error_line(text)


def test_serve_refuses_a_port_in_use(capsys, tmp_path, taken_port):
    write_sphere_scene(tmp_path / "ds" / "s", n_frames=2, width=48, height=36)
    code, text = run_cli(capsys, "serve", tmp_path / "ds", "--port", taken_port)
    assert code == 1 and f"--port: {taken_port} is already in use" in error_line(text)



def test_help_into_a_closed_pipe_is_quiet():
    """``cadon-viz ship --help | head -1``: the reader leaves before the help is written."""
    proc = subprocess.Popen([sys.executable, "-m", "cadon_viz.cli", "ship", "--help"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # before the interpreter has imported anything, so every write fails
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141, err
    assert "Traceback" not in err and "BrokenPipe" not in err, err
