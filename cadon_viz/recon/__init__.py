"""TSDF reconstruction of scenes (open3d's VoxelBlockGrid) and meshes coloured by
descriptors.
"""

from cadon_viz.registry import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(__name__, {
    "Mesh": "tsdf",
    "TSDFConfig": "tsdf",
    "read_ply": "tsdf",
    "reconstruct_scene": "tsdf",
    "write_ply": "tsdf",
})
