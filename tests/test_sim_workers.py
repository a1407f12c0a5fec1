"""The ground-truth worker processes: results in order, shared-memory slots reused and
regrown, failures and cancellations that leave later frames intact, a dead worker."""

from __future__ import annotations

import hashlib
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from cadon_viz.data import layout
from cadon_viz.data.scene_files import read_instance_mask
from cadon_viz.geometry import intrinsics_from_fov
from cadon_viz.sim.truth import FrameTruth, RenderedFrame
from cadon_viz.sim.workers import SLOTS, FrameWorkers


def _truth() -> FrameTruth:
    T_object = np.eye(4)
    T_object[:3, 3] = [0.0, 0.0, 0.5]
    return FrameTruth(
        lut=np.array([0, 1, 0], dtype=np.uint16),  # body 0 is instance 1
        canon={1: (T_object, np.array([0.2, 0.2, 0.2]))},
        keypoints={1: (["centre", "off"], np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0]]))},
    )


def _frame(scene: Path, index: int, seed: int, size=(48, 64)) -> RenderedFrame:
    rng = np.random.default_rng(seed)
    h, w = size
    seg = np.full(size, -1, dtype=np.int32)
    seg[h // 4: 3 * h // 4, w // 4: 3 * w // 4] = 0
    depth = np.where(seg == 0, 0.5, 2.0).astype(np.float32)
    rgb = rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
    return RenderedFrame(scene, index, rgb, depth, seg, np.eye(4),
                         intrinsics_from_fov(w, h, 60.0))


def _files(scene: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(scene.rglob("*.png"))}


def test_worker_results_and_files_match_inline(tmp_path):
    truth = _truth()
    frames = [_frame(tmp_path / "a", i, i) for i in range(SLOTS + 3)]  # slots are reused
    frames.append(_frame(tmp_path / "a", len(frames), 99, size=(96, 128)))  # a slot regrows
    with FrameWorkers(0) as inline:
        expected = [inline.submit(f, truth).result() for f in frames]
    want = _files(tmp_path / "a")
    with FrameWorkers(1) as workers:
        futures = []
        for f in frames:
            moved = RenderedFrame(tmp_path / "b", f.index, f.rgb, f.depth, f.seg,
                                  f.T_world_camera, f.K)
            futures.append(workers.submit(moved, truth))
        got = [future.result() for future in futures]
    assert got == expected
    assert expected[0][1]["centre"][3] is True  # the object's centre is seen
    assert _files(tmp_path / "b") == want
    ids = read_instance_mask(layout.instance_mask_path(tmp_path / "b", 0))
    assert set(np.unique(ids)) == {0, 1}


def test_a_failed_or_cancelled_frame_leaves_later_frames_intact(tmp_path):
    truth = _truth()
    blocked = tmp_path / "not_a_folder"
    blocked.write_text("a file where the scene folder should be")
    with FrameWorkers(1) as workers:
        bad = workers.submit(_frame(blocked, 0, 0), truth)
        cancelled = workers.submit(_frame(tmp_path / "s", 1, 1), truth)
        assert cancelled.cancel()
        good = workers.submit(_frame(tmp_path / "s", 2, 2), truth)
        assert good.result()[1]["centre"][3] is True
        with pytest.raises(OSError):
            bad.result()
        assert cancelled.cancelled()
        again = workers.submit(_frame(tmp_path / "s", 3, 3), truth)
        assert again.result() == good.result()
    assert layout.rgb_path(tmp_path / "s", 3).is_file()


def test_a_cancelled_oldest_frame_with_every_slot_taken(tmp_path):
    truth = _truth()
    with FrameWorkers(1) as workers:
        futures = [workers.submit(_frame(tmp_path / "s", i, i), truth) for i in range(SLOTS)]
        assert futures[0].cancel()
        more = [workers.submit(_frame(tmp_path / "s", SLOTS + i, i), truth) for i in range(2)]
        assert all(f.result()[1]["centre"][3] for f in futures[1:] + more)


def test_a_dead_worker_fails_every_waiting_frame_and_takes_no_more(tmp_path):
    truth = _truth()
    with FrameWorkers(1) as workers:
        first = workers.submit(_frame(tmp_path / "s", 0, 0), truth)
        first.result()
        process = workers._workers[0]._link.process
        os.kill(process.pid, signal.SIGKILL)
        process.join()
        stop = r"worker process stopped \(exit code -9\)"
        waiting = []
        with pytest.raises(RuntimeError, match=stop):  # at the latest when a reply is due
            for i in range(1, 2 * SLOTS):
                waiting.append(workers.submit(_frame(tmp_path / "s", i, i), truth))
            waiting[-1].result()
        for future in waiting:
            with pytest.raises(RuntimeError, match=stop):
                future.result()
        with pytest.raises(RuntimeError, match=stop):
            workers.submit(_frame(tmp_path / "s", 9, 9), truth)


def test_view_finder_gives_the_inline_poses_even_after_a_scene_stopped_early():
    from cadon_viz.geometry import look_at
    from cadon_viz.sim.world import World

    rng = np.random.default_rng(0)
    centre = np.array([0.0, 0.0, 0.65])
    candidates = [look_at(centre + np.r_[rng.uniform(-0.4, 0.4, 2), rng.uniform(0.1, 0.9)],
                          centre) for _ in range(12)]
    with World(renderer="tiny") as world, FrameWorkers(1, world.config) as workers:
        inline = list(FrameWorkers(0).views(world, candidates, 4))
        assert 0 < len(inline) <= 4
        stopped = workers.views(world, candidates, 4)
        next(stopped)  # a scene that failed after its first frame
        for _ in range(2):
            got = list(workers.views(world, candidates, 4))
            assert len(got) == len(inline)
            for (T_a, q_a), (T_b, q_b) in zip(got, inline, strict=True):
                np.testing.assert_array_equal(T_a, T_b)
                np.testing.assert_array_equal(q_a, q_b)
