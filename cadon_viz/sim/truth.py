"""Per-frame ground truth and the frame files, computed and written off the render loop.

A rendered frame (colour, metric depth, pybullet body ids) becomes, in a worker
process: millimetre depth, instance ids, the object mask, canonical
coordinates, projected keypoints and the five image files of the frame. The
render loop only commits the frame (``pose_data.yaml``) once its files are on
disk, so the on-disk guarantees of :class:`cadon_viz.data.SceneWriter` hold.
:mod:`cadon_viz.sim.workers` runs this in worker processes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cadon_viz.sim import maths


@dataclass(frozen=True)
class FrameTruth:
    """What turns one scene's renders into ground truth (small, picklable).

    Attributes:
        lut: uint16, pybullet body id + 1 -> instance id (0 for the robot, table,
            background), with one 0 past the last body, so that clipping sends any
            unknown id to 0.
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
        lut = np.zeros(max(bodies) + 3, dtype=np.uint16)
        for body, instance in bodies.items():
            if not 0 <= instance <= 65535:  # they are written as uint16
                raise ValueError(f"instance ids must lie in 0..65535, got {instance}")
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
        """Instance ids ``(H, W)`` uint16 from pybullet body ids (-1 = background)."""
        return np.take(self.lut, np.asarray(seg) + 1, mode="clip")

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
    from cadon_viz.data.scene_files import DEPTH_SCALE, depth_to_mm, encode_canonical
    from cadon_viz.data.writer import write_frame_files

    mm = depth_to_mm(frame.depth)
    depth_q = mm.astype(np.float32) / DEPTH_SCALE  # exactly what read_depth returns
    ids = truth.instances(frame.seg)
    rows, cols, values = maths.canonical_points(frame.depth, frame.K, frame.T_world_camera, ids,
                                                truth.canon)
    canonical = np.zeros(frame.depth.shape + (3,), dtype=np.uint16)  # encoded, 0 = off
    canonical[rows, cols] = encode_canonical(values)
    keypoints = truth.frame_keypoints(frame.K, frame.T_world_camera, depth_q, ids)
    write_frame_files(frame.scene_dir, frame.index, frame.rgb, mm, ids > 0, ids, canonical)
    return keypoints
