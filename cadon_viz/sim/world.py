"""The pybullet world: a table, a Franka Panda carrying an RGB-D camera, objects.

All pybullet calls of the package live here. The camera is rigidly mounted on
the Panda's hand, ``camera_offset`` metres in front of the grasp target and
looking along the gripper's approach axis (so the fingers stay out of view).
A viewpoint is reached by inverse kinematics; the pose written to disk is the
camera pose from forward kinematics of the joint angles actually set, and the
image is rendered from exactly that pose.
"""

from __future__ import annotations

import contextlib
import os
import pkgutil
import sys
from dataclasses import dataclass

import numpy as np

from cadon_viz.sim import maths
from cadon_viz.sim.objects import ObjectAsset

PANDA_CAMERA_LINK = 11  # panda_grasptarget_hand
PANDA_ARM_JOINTS = 7
PANDA_REST = (0.0, -0.5, 0.0, -2.3, 0.0, 1.9, 0.8, 0.02, 0.02)
_ANNOUNCED: set[str] = set()


def _load_triton_first() -> None:
    """Imports triton (torch's GPU compiler, pulled in by torchvision) if it is installed.

    Mesa's llvmpipe behind the EGL plugin and triton each bring their own LLVM; loading
    triton *after* llvmpipe segfaults the process (seen with torch 2.14 + Mesa 22), the
    other order works. A process that renders and then trains (``cadon-viz demo``, tests)
    would otherwise crash the first time torchvision is imported.
    """
    try:
        import triton  # noqa: F401
    except ImportError:
        pass


@dataclass(frozen=True)
class WorldConfig:
    """Fixed layout of the capture rig.

    Attributes:
        table_z: Height of the table top (pybullet_data ``table/table.urdf``).
        robot_xy: Panda base position on the table.
        near: Near clipping plane (metres).
        far: Far clipping plane (metres).
        camera_offset: Camera distance in front of the grasp target.
        ik_position_tol: Largest accepted IK position error (metres).
        ik_angle_tol_deg: Largest accepted IK orientation error.
        ik_iterations: IK iterations per attempt.
        ik_give_up: Position error (metres) after the first attempt beyond which a
            viewpoint counts as unreachable without a second attempt (nearly all
            that end up reachable are within 1 cm by then; this halves the IK time).
        shadows: Render shadows.
    """

    table_z: float = 0.625
    robot_xy: tuple[float, float] = (-0.55, 0.0)
    near: float = 0.02
    far: float = 4.0
    camera_offset: float = 0.03
    ik_position_tol: float = 0.004
    ik_angle_tol_deg: float = 1.5
    ik_iterations: int = 100
    ik_give_up: float = 0.05
    shadows: bool = True


@contextlib.contextmanager
def _quiet():
    """Silences C-level stdout (the EGL plugin prints to it) for the duration."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no real stdout
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


class World:
    """One pybullet DIRECT client with the capture rig.

    Args:
        config: Rig layout.
        renderer: ``auto`` (EGL where the plugin loads, else TinyRenderer), ``egl``
            or ``tiny``; ``none`` is TinyRenderer without the notice, for a world that
            only does inverse kinematics.
    """

    def __init__(self, config: WorldConfig | None = None, renderer: str = "auto"):
        import pybullet as p
        import pybullet_data

        if renderer not in ("auto", "egl", "tiny", "none"):
            raise ValueError(f"renderer must be auto, egl, tiny or none, not {renderer!r}")
        self.p = p
        self.config = config or WorldConfig()
        self.data_path = pybullet_data.getDataPath()
        with _quiet():
            self.client = p.connect(p.DIRECT)
            self.renderer, self._plugin = "tiny", -1
            egl = pkgutil.get_loader("eglRenderer") if renderer in ("auto", "egl") else None
            if egl is not None:
                _load_triton_first()
                self._plugin = p.loadPlugin(egl.get_filename(), "_eglRendererPlugin",
                                            physicsClientId=self.client)
                if self._plugin >= 0:
                    self.renderer = "egl"
        if renderer == "egl" and self.renderer != "egl":
            raise RuntimeError("the EGL renderer plugin did not load")
        if self.renderer not in _ANNOUNCED and renderer != "none":  # none: IK only
            _ANNOUNCED.add(self.renderer)
            name = "EGL (hardware OpenGL)" if self.renderer == "egl" else "TinyRenderer (CPU)"
            print(f"cadon-viz sim: rendering with {name}", file=sys.stderr)
        self._distractor_boxes: dict[str, np.ndarray] = {}
        self._rendered = False
        self.robot: int | None = None
        self.reset()

    # ------------------------------------------------------------------ scene

    def reset(self, table_rgba: tuple[float, float, float, float] = (1, 1, 1, 1)) -> None:
        """Empties the world but for the ground, the table and the Panda (at rest).

        The first call loads those; later calls remove the objects added since and
        re-tint the table, which leaves the same world as a fresh load at a tenth of
        the cost (loading the Panda's meshes took 130 ms a scene).
        """
        p, c = self.p, self.client
        if self.robot is None:
            p.resetSimulation(physicsClientId=c)
            p.setAdditionalSearchPath(self.data_path, physicsClientId=c)
            p.loadURDF("plane.urdf", physicsClientId=c)
            self.table = p.loadURDF("table/table.urdf", physicsClientId=c)
            x, y = self.config.robot_xy
            self.robot = p.loadURDF("franka_panda/panda.urdf", [x, y, self.config.table_z],
                                    useFixedBase=True, physicsClientId=c)
            info = [p.getJointInfo(self.robot, j, physicsClientId=c)
                    for j in range(p.getNumJoints(self.robot, physicsClientId=c))]
            self._movable = [i[0] for i in info if i[2] != p.JOINT_FIXED]
            self._lower = [i[8] for i in info if i[2] != p.JOINT_FIXED]
            self._upper = [i[9] for i in info if i[2] != p.JOINT_FIXED]
            self._objects: list[int] = []
        for body in self._objects:
            p.removeBody(body, physicsClientId=c)
        self._objects = []
        p.changeVisualShape(self.table, -1, rgbaColor=list(table_rgba), physicsClientId=c)
        self.set_arm(np.array(PANDA_REST))

    def add_object(self, asset: ObjectAsset, T_world_object: np.ndarray) -> int:
        """Adds a visual-only body; returns its pybullet id."""
        p, c = self.p, self.client
        pos, quat = maths.matrix_to_pos_quat(T_world_object)
        if asset.is_urdf:
            body = p.loadURDF(str(asset.mesh_file), pos, quat, useFixedBase=True,
                              globalScaling=asset.scale, physicsClientId=c)
            self._objects.append(body)
            return body
        shape = p.createVisualShape(
            p.GEOM_MESH, fileName=str(asset.mesh_file), meshScale=[asset.scale] * 3,
            visualFramePosition=[float(-x) for x in asset.origin], physicsClientId=c,
        )
        body = p.createMultiBody(0, -1, shape, pos, quat, physicsClientId=c)
        s = asset.specular
        p.changeVisualShape(body, -1, specularColor=[s, s, s], physicsClientId=c)
        self._objects.append(body)
        return body

    def urdf_box(self, asset: ObjectAsset) -> np.ndarray:
        """Corners ``(8, 3)`` of a URDF object's bounding box in its base frame."""
        if asset.name not in self._distractor_boxes:
            p, c = self.p, self.client
            body = p.loadURDF(str(asset.mesh_file), [0, 0, -5], useFixedBase=True,
                              globalScaling=asset.scale, physicsClientId=c)
            lo, hi = (np.array(v) for v in p.getAABB(body, physicsClientId=c))
            p.removeBody(body, physicsClientId=c)
            lo, hi = lo - [0, 0, -5], hi - [0, 0, -5]
            grid = np.stack(np.meshgrid(*zip(lo, hi, strict=True), indexing="ij"), -1)
            self._distractor_boxes[asset.name] = grid.reshape(-1, 3)
        return self._distractor_boxes[asset.name]

    # ------------------------------------------------------------------ robot

    def set_arm(self, q: np.ndarray) -> None:
        for j, value in zip(self._movable, q, strict=True):
            self.p.resetJointState(self.robot, j, float(value), physicsClientId=self.client)

    def camera_pose(self) -> np.ndarray:
        """``T_world_camera`` of the hand camera for the current joint angles."""
        state = self.p.getLinkState(self.robot, PANDA_CAMERA_LINK, computeForwardKinematics=True,
                                    physicsClientId=self.client)
        T = maths.pose_matrix(state[4], state[5])
        T[:3, 3] += T[:3, 2] * self.config.camera_offset
        return T

    def reach(self, T_world_camera: np.ndarray, attempts: int = 2
              ) -> tuple[np.ndarray, np.ndarray] | None:
        """Moves the camera to a desired pose by IK.

        Returns:
            ``(T_world_camera_actual, joint_angles)``, or ``None`` when the IK
            residual stays above the tolerances (unreachable viewpoint).
        """
        p, c = self.p, self.client
        T_link = np.array(T_world_camera, dtype=np.float64)
        T_link[:3, 3] -= T_link[:3, 2] * self.config.camera_offset
        pos, quat = maths.matrix_to_pos_quat(T_link)
        self.set_arm(np.array(PANDA_REST))
        ranges = [u - lo for lo, u in zip(self._lower, self._upper, strict=True)]
        cfg = self.config
        for _ in range(attempts):
            q = p.calculateInverseKinematics(
                self.robot, PANDA_CAMERA_LINK, pos, quat, lowerLimits=self._lower,
                upperLimits=self._upper, jointRanges=ranges, restPoses=list(PANDA_REST),
                maxNumIterations=cfg.ik_iterations, residualThreshold=1e-6,
                physicsClientId=c,
            )
            q = np.clip(np.array(q), self._lower, self._upper)
            self.set_arm(q)
            actual = self.camera_pose()
            if self._close(actual, T_world_camera):
                return actual, q
            if np.linalg.norm(actual[:3, 3] - T_world_camera[:3, 3]) > cfg.ik_give_up:
                return None
        return None

    def _close(self, T_a: np.ndarray, T_b: np.ndarray) -> bool:
        dpos = np.linalg.norm(T_a[:3, 3] - T_b[:3, 3])
        cos = np.clip((np.trace(T_a[:3, :3].T @ T_b[:3, :3]) - 1) / 2, -1, 1)
        angle = np.degrees(np.arccos(cos))
        return dpos <= self.config.ik_position_tol and angle <= self.config.ik_angle_tol_deg

    # ------------------------------------------------------------------ camera

    def render(self, T_world_camera: np.ndarray, K: np.ndarray, width: int, height: int,
               light_direction=(0.4, -0.3, 1.0)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Renders colour, metric depth and body ids in one ``getCameraImage`` call.

        Returns:
            ``rgb`` uint8 ``(H, W, 3)``, ``depth`` float32 metres ``(H, W)`` (0 = nothing),
            ``bodies`` int32 ``(H, W)`` pybullet body ids (-1 = background).
        """
        p, cfg = self.p, self.config
        renderer = p.ER_BULLET_HARDWARE_OPENGL if self.renderer == "egl" else p.ER_TINY_RENDERER
        quiet = _quiet() if not self._rendered else contextlib.nullcontext()
        with quiet:  # the EGL plugin prints on its first frame
            _, _, rgba, zbuf, seg = p.getCameraImage(
                width, height, maths.gl_view_matrix(T_world_camera),
                maths.gl_projection_matrix(K, width, height, cfg.near, cfg.far),
                shadow=int(cfg.shadows), lightDirection=list(light_direction),
                renderer=renderer, physicsClientId=self.client,
            )
        self._rendered = True
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]
        depth = maths.zbuffer_to_depth(np.asarray(zbuf).reshape(height, width), cfg.near, cfg.far)
        bodies = np.asarray(seg, dtype=np.int32).reshape(height, width)
        return np.ascontiguousarray(rgb), depth, bodies

    def close(self) -> None:
        if self.client < 0:
            return
        with _quiet():
            if self._plugin >= 0:
                self.p.unloadPlugin(self._plugin, physicsClientId=self.client)
            self.p.disconnect(physicsClientId=self.client)
        self.client = -1

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
