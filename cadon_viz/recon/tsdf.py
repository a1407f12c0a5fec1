"""TSDF fusion of a scene's RGB-D frames into a coloured triangle mesh.

Uses open3d's tensor ``VoxelBlockGrid``; the legacy ``ScalableTSDFVolume``
returns empty meshes in open3d 0.20.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from cadon_viz.data import layout
from cadon_viz.data.errors import DatasetError
from cadon_viz.data.files import FILE_MODE, atomic_write_yaml
from cadon_viz.data.scene import Frame, Scene
from cadon_viz.data.scene_files import DEPTH_SCALE
from cadon_viz.geometry import invert_transform


@dataclass(frozen=True)
class TSDFConfig:
    """TSDF fusion settings.

    Attributes:
        voxel_size: Voxel edge in metres.
        trunc_voxels: Truncation distance in voxels.
        depth_max: Depth beyond this (metres) is ignored.
        block_count: Voxel blocks to preallocate (grows if needed).
        masked: Fuse only pixels inside the object mask (cleaner object meshes).
    """

    voxel_size: float = 0.004
    trunc_voxels: float = 4.0
    depth_max: float = 3.0
    block_count: int = 20_000
    masked: bool = False


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh as plain arrays."""

    vertices: np.ndarray  # (V, 3) float64 metres, world frame
    triangles: np.ndarray  # (F, 3) int
    colors: np.ndarray  # (V, 3) float in [0, 1]


def fuse(frames: Iterable[Frame], config: TSDFConfig = TSDFConfig()) -> Mesh:
    """Fuses RGB-D frames (world poses and intrinsics from each frame) into a mesh."""
    import open3d as o3d
    import open3d.core as o3c

    device = o3c.Device("CPU:0")
    grid = o3d.t.geometry.VoxelBlockGrid(
        attr_names=("tsdf", "weight", "color"),
        attr_dtypes=(o3c.float32, o3c.float32, o3c.float32),
        attr_channels=((1), (1), (3)),
        voxel_size=config.voxel_size,
        block_resolution=8,
        block_count=config.block_count,
        device=device,
    )
    fused = 0
    for frame in frames:
        depth_m = np.array(frame.depth())
        if config.masked:
            depth_m[~frame.mask()] = 0.0
        depth_mm = np.round(depth_m * DEPTH_SCALE).astype(np.uint16)
        depth = o3d.t.geometry.Image(o3c.Tensor(depth_mm)).to(device)
        color = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(frame.rgb()))).to(device)
        intrinsic = o3c.Tensor(np.asarray(frame.K, dtype=np.float64))
        extrinsic = o3c.Tensor(invert_transform(np.asarray(frame.T_world_camera, np.float64)))
        scale, far, trunc = DEPTH_SCALE, config.depth_max, config.trunc_voxels
        blocks = grid.compute_unique_block_coordinates(
            depth, intrinsic, extrinsic, scale, far, trunc_voxel_multiplier=trunc
        )
        grid.integrate(
            blocks, depth, color, intrinsic, intrinsic, extrinsic, scale, far,
            trunc_voxel_multiplier=trunc,
        )
        fused += 1
    if fused == 0:
        raise ValueError("no frames to fuse")
    # open3d keeps only voxels seen by >= 3 frames by default, which empties scenes of few
    # (or little-overlapping) frames; ask for fewer views there
    threshold = min(3.0, max(1.0, fused / 4))
    mesh = grid.extract_triangle_mesh(weight_threshold=threshold).to_legacy()
    colors = np.asarray(mesh.vertex_colors)
    vertices = np.asarray(mesh.vertices)
    if colors.shape[0] != vertices.shape[0]:
        colors = np.full_like(vertices, 0.7)
    return Mesh(vertices, np.asarray(mesh.triangles), np.clip(colors, 0.0, 1.0))


def write_ply(path: Path, mesh: Mesh) -> None:
    """Writes a coloured binary PLY through a temporary file and a rename."""
    import open3d as o3d

    legacy = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(mesh.vertices), o3d.utility.Vector3iVector(mesh.triangles)
    )
    legacy.vertex_colors = o3d.utility.Vector3dVector(mesh.colors)
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".ply")
    os.fchmod(fd, FILE_MODE)  # open3d rewrites the file in place, keeping the mode
    os.close(fd)
    try:
        if not o3d.io.write_triangle_mesh(tmp, legacy, write_ascii=False):
            raise OSError(f"{path}: open3d could not write the mesh")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_ply(path: Path) -> Mesh:
    import open3d as o3d

    if not Path(path).is_file():
        raise DatasetError(path, "mesh file is missing")
    legacy = o3d.io.read_triangle_mesh(str(path))
    vertices = np.asarray(legacy.vertices)
    if vertices.size == 0:
        raise DatasetError(path, "mesh is empty or unreadable")
    colors = np.asarray(legacy.vertex_colors)
    if colors.shape != vertices.shape:
        colors = np.full_like(vertices, 0.7)
    return Mesh(vertices, np.asarray(legacy.triangles), colors)


def simplify(mesh: Mesh, max_triangles: int) -> Mesh:
    """The mesh with at most ``max_triangles`` triangles (quadric decimation, colours kept).

    A TSDF mesh has 30k-100k triangles; drawing one in a software-rendered browser
    costs about 1 ms per thousand triangles a frame, so the app shows simplified copies.
    Returns ``mesh`` itself when it is already small enough.
    """
    if max_triangles < 1:
        raise ValueError(f"max_triangles must be positive, got {max_triangles}")
    if len(mesh.triangles) <= max_triangles:
        return mesh
    import open3d as o3d

    legacy = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(mesh.vertices), o3d.utility.Vector3iVector(mesh.triangles)
    )
    legacy.vertex_colors = o3d.utility.Vector3dVector(mesh.colors)
    small = legacy.simplify_quadric_decimation(int(max_triangles))
    small.remove_unreferenced_vertices()
    return Mesh(np.asarray(small.vertices), np.asarray(small.triangles),
                np.clip(np.asarray(small.vertex_colors), 0.0, 1.0))


def reconstruct_scene(scene: Scene, config: TSDFConfig = TSDFConfig()) -> Path:
    """Fuses one scene, writes ``processed/fusion_mesh.ply`` and records it in scene.yaml."""
    from cadon_viz.data.scene import SceneMeta

    if not scene.frames:
        raise DatasetError(layout.pose_data_path(scene.path), "lists no frame: nothing to fuse")
    mesh = fuse(scene.frames, config)
    if mesh.triangles.shape[0] == 0:
        raise DatasetError(scene.path, "TSDF fusion produced an empty mesh (check depth and poses)")
    out = layout.default_mesh_path(scene.path)
    write_ply(out, mesh)
    meta_file = layout.scene_meta_path(scene.path)
    meta = scene.meta if meta_file.is_file() else SceneMeta()
    rel = str(out.relative_to(scene.path))
    if meta.mesh != rel:
        atomic_write_yaml(meta_file, replace(meta, mesh=rel).to_dict())
    return out
