"""The state every client of the browser app shares: :class:`AppContext`.

Shared, read-mostly state (the dataset, the models, the frame and descriptor caches,
meshes, the graph, the TSNE results), each cache behind its own lock. The panels read
it; :mod:`cadon_viz.viz.app` creates it once per server.

Example:
    >>> ctx = AppContext.create(Dataset.open("data/demo"), standin_models())  # doctest: +SKIP
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from cadon_viz.data.scene import Dataset
from cadon_viz.viz.cache import DescriptorCache, FrameCache, FrameKey
from cadon_viz.viz.models import NamedModel
from cadon_viz.viz.object_context import ContextImages

if TYPE_CHECKING:
    from cadon_viz.recon.tsdf import Mesh
    from cadon_viz.viz.rerun_export import RerunLog


@dataclass(eq=False)
class AppContext:
    """State shared by every client.

    Attributes:
        dataset: The dataset being browsed.
        models: Loaded models, in display order.
        frames: Decoded frames.
        descriptors: Descriptor images per (frame, model).
        graph: The similarity graph, if one was given.
        rerun: Where what the app shows is also logged, if asked.
        contexts: The object context search's images (the Match panel's option).
    """

    dataset: Dataset
    models: list[NamedModel]
    frames: FrameCache
    descriptors: DescriptorCache
    graph: Any = None
    rerun: RerunLog | None = None
    _meshes: dict[tuple[str, int | None], Mesh | None] = field(default_factory=dict)
    _mesh_lock: threading.Lock = field(default_factory=threading.Lock)
    tsne_results: dict[str, Any] = field(default_factory=dict)
    tsne_lock: threading.Lock = field(default_factory=threading.Lock)
    contexts: ContextImages | None = None

    @staticmethod
    def create(
        dataset: Dataset, models: list[NamedModel], graph: Any = None,
        rerun: RerunLog | None = None,
    ) -> AppContext:
        frames = FrameCache(dataset)
        descriptors = DescriptorCache(frames, models)
        return AppContext(dataset, models, frames, descriptors, graph, rerun,
                          contexts=ContextImages(frames, descriptors))

    def frame_keys(self) -> list[FrameKey]:
        """Every frame of the dataset as ``(scene, index)``."""
        return [(s.name, i) for s in self.dataset for i in s.indices]

    def mesh(self, scene: str, max_triangles: int | None = None) -> Mesh | None:
        """The scene's TSDF mesh, read once (None if it has not been reconstructed).

        Args:
            scene: Scene name.
            max_triangles: Return a copy simplified to at most this many triangles
                (made once and kept), for display.
        """
        with self._mesh_lock:
            if (scene, None) not in self._meshes:
                from cadon_viz.recon.tsdf import read_ply

                path = self.dataset.scene(scene).mesh_path
                self._meshes[(scene, None)] = read_ply(path) if path is not None else None
            full = self._meshes[(scene, None)]
            if full is None or max_triangles is None:
                return full
            if (scene, max_triangles) not in self._meshes:
                from cadon_viz.recon.tsdf import simplify

                self._meshes[(scene, max_triangles)] = simplify(full, max_triangles)
            return self._meshes[(scene, max_triangles)]
