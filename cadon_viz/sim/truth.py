"""Per-frame ground truth and the frame files, computed and written off the render loop.

A rendered frame (colour, metric depth, pybullet body ids) becomes, in a worker
process: millimetre depth, instance ids, the object mask, canonical
coordinates, projected keypoints and the five image files of the frame. The
render loop only commits the frame (``pose_data.yaml``) once its files are on
disk, so the on-disk guarantees of :class:`cadon_viz.data.SceneWriter` hold.

Why a process and not a thread: pybullet keeps the GIL while it renders, so a
writer thread only ran between frames; a process encodes PNGs while the next
frame renders.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cadon_viz.sim import maths


@dataclass(frozen=True)
class FrameTruth:
    """What turns one scene's renders into ground truth (small, picklable).

    Attributes:
        lut: pybullet body id + 1 -> instance id (0 for the robot, table, background).
        canon: instance id -> ``(T_world_object, half_size)`` of categorised instances.
        keypoints: instance id -> ``(names, canonical points (N, 3))``.
    """

    lut: np.ndarray
    canon: dict[int, tuple[np.ndarray, np.ndarray]]
    keypoints: dict[int, tuple[list[str], np.ndarray]]

    @staticmethod
    def create(placements, bodies: dict[int, int], categories: dict) -> FrameTruth:
        """From a plan's placements, ``{body id: instance id}`` and the object set's
        categories."""
        lut = np.zeros(max(bodies) + 2, dtype=np.int32)
        for body, instance in bodies.items():
            lut[body + 1] = instance
        canon = {p.instance_id: (p.T_world_object, np.asarray(p.asset.half_size))
                 for p in placements if p.asset.category is not None}
        keypoints = {
            p.instance_id: (list(kps), np.array(list(kps.values()), dtype=np.float64))
            for p in placements if p.asset.category is not None
            for kps in [categories[p.asset.category].keypoints]
        }
        return FrameTruth(lut, canon, keypoints)

    def instances(self, seg: np.ndarray) -> np.ndarray:
        """Instance ids ``(H, W)`` from pybullet body ids (-1 = background)."""
        n = len(self.lut)
        inside = (seg >= -1) & (seg < n - 1)
        return np.where(inside, self.lut[np.clip(seg + 1, 0, n - 1)], 0)

    def frame_keypoints(self, K, T_world_camera, depth_q, ids) -> dict[int, dict[str, list]]:
        """instance id -> keypoint -> ``[u, v, z, visible]`` in one frame."""
        out = {}
        for instance_id, (names, canon) in self.keypoints.items():
            T_obj, half = self.canon[instance_id]
            uv, z, vis = maths.project_keypoints(canon, T_obj, half, K, T_world_camera, depth_q,
                                                 ids, instance_id)
            out[instance_id] = {
                n: [round(float(uv[i, 0]), 3), round(float(uv[i, 1]), 3),
                    round(float(z[i]), 5), bool(vis[i])]
                for i, n in enumerate(names)
            }
        return out


@dataclass(frozen=True)
class RenderedFrame:
    """One render, as the worker receives it."""

    scene_dir: Path
    index: int
    rgb: np.ndarray
    depth: np.ndarray  # float32 metres
    seg: np.ndarray  # int32 body ids
    T_world_camera: np.ndarray
    K: np.ndarray


def truth_and_files(frame: RenderedFrame, truth: FrameTruth) -> dict[int, dict[str, list]]:
    """Computes a frame's ground truth, writes its files (each atomically) and returns
    its keypoints. Does not commit the frame."""
    from cadon_viz.data import layout
    from cadon_viz.data.writer import write_frame_files

    mm = layout.depth_to_mm(frame.depth)
    depth_q = mm.astype(np.float32) / layout.DEPTH_SCALE  # exactly what read_depth returns
    ids = truth.instances(frame.seg)
    canonical = maths.canonical_coordinates(frame.depth, frame.K, frame.T_world_camera, ids,
                                            truth.canon)
    keypoints = truth.frame_keypoints(frame.K, frame.T_world_camera, depth_q, ids)
    write_frame_files(frame.scene_dir, frame.index, frame.rgb, mm, ids > 0, ids, canonical)
    return keypoints


class FrameWorkers:
    """A worker process for :func:`truth_and_files`, started once per generate run.

    Args:
        processes: Worker processes; 0 computes in the calling thread (tests, debugging).
    """

    def __init__(self, processes: int = 1):
        self.processes = int(processes)
        self._pool: ProcessPoolExecutor | None = None
        if self.processes > 0:
            # spawn: forking a process that holds an EGL context and LLVM threads is unsafe
            self._pool = ProcessPoolExecutor(
                self.processes, mp_context=multiprocessing.get_context("spawn"))
            self._pool.submit(_warm).result()  # imports done before the first frame

    def submit(self, frame: RenderedFrame, truth: FrameTruth) -> Future:
        if self._pool is None:
            future: Future = Future()
            try:
                future.set_result(truth_and_files(frame, truth))
            except Exception as exc:  # noqa: BLE001 - handed to the caller via the future
                future.set_exception(exc)
            return future
        return self._pool.submit(truth_and_files, frame, truth)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> FrameWorkers:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _warm() -> None:
    import cadon_viz.data.writer  # noqa: F401
