"""``--rerun FILE.rrd``: what the app shows, written to a Rerun recording.

Entities:
    ``scenes/<scene>/mesh``                 Mesh3D of the TSDF reconstruction
    ``scenes/<scene>/camera``               Transform3D + Pinhole per frame (timeline ``frame``)
    ``scenes/<scene>/camera/rgb|depth|mask``  the frame's images
    ``scenes/<scene>/camera/descriptors/<model>``  descriptor colours of the frames the app
                                            coloured (Match selections, Scenes frames)
    ``scenes/<scene>/mesh_descriptors/<model>``  the mesh in a model's descriptor colours
                                            (when the Scenes panel colours it)
    ``graph``                               GraphNodes + GraphEdges of the similarity graph
    ``matches/source``                      the clicked pixel (timeline ``click``)
    ``matches/<model>/t<i>``                match pixel and heatmap per model and target
    ``matches/<model>/t<i>/grasp``          the match's 3D point

Clicks are queued and written by a background thread, so the click path
never waits on the file.
"""

from __future__ import annotations

import queue
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from cadon_viz.viz.cache import FrameCache, FrameKey, frame_label

if TYPE_CHECKING:
    from cadon_viz.data.scene import Dataset
    from cadon_viz.recon.tsdf import Mesh
    from cadon_viz.viz.matching import MatchResult

_STOP = object()


class SharedState(Protocol):
    """What :meth:`RerunLog.log_dataset` reads of the app's shared state (an
    :class:`~cadon_viz.viz.context.AppContext`)."""

    dataset: Dataset
    frames: FrameCache
    graph: Any

    def mesh(self, scene: str, max_triangles: int | None = None) -> Mesh | None: ...


def _entity(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in text)


class RerunLog:
    """A Rerun recording saved to ``path``, fed from the app.

    Args:
        path: Output ``.rrd`` file.
        max_frames: Frames logged per scene (evenly spaced), to bound the file size.
    """

    def __init__(self, path: Path | str, max_frames: int = 60):
        import rerun as rr

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.max_frames = max_frames
        self.rec = rr.RecordingStream("cadon-viz")
        self.rec.save(str(self.path))
        self._queue: queue.Queue = queue.Queue()
        self._clicks = 0
        self._coloured: set = set()  # what log_*_colours already queued
        self._thread = threading.Thread(target=self._drain, name="rerun-log", daemon=True)
        self._thread.start()

    # ---------------------------------------------------------------- static content

    def log_dataset(self, ctx: SharedState) -> None:
        """Meshes, cameras and images of every scene, and the similarity graph."""
        self._queue.put(("dataset", ctx))

    def _log_dataset(self, ctx: SharedState) -> None:
        import rerun as rr

        rec = self.rec
        rec.log("scenes", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for scene in ctx.dataset:
            base = f"scenes/{_entity(scene.name)}"
            mesh = ctx.mesh(scene.name)
            if mesh is not None:
                colours = np.round(np.clip(mesh.colors, 0, 1) * 255).astype(np.uint8)
                rec.log(f"{base}/mesh", rr.Mesh3D(
                    vertex_positions=mesh.vertices.astype(np.float32),
                    triangle_indices=mesh.triangles.astype(np.uint32),
                    vertex_colors=colours), static=True)
            frames = scene.frames
            step = max(1, int(np.ceil(len(frames) / self.max_frames)))
            for frame in frames[::step]:
                fr = ctx.frames.get((scene.name, frame.index))
                rec.set_time("frame", sequence=frame.index)
                T = fr.T_world_camera
                rec.log(f"{base}/camera", rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
                rec.log(f"{base}/camera", rr.Pinhole(
                    image_from_camera=fr.K, resolution=[fr.rgb.shape[1], fr.rgb.shape[0]],
                    camera_xyz=rr.ViewCoordinates.RDF))
                rec.log(f"{base}/camera/rgb", rr.Image(fr.rgb))
                rec.log(f"{base}/camera/depth", rr.DepthImage(fr.depth, meter=1.0))
                rec.log(f"{base}/camera/mask", rr.SegmentationImage(fr.mask.astype(np.uint8)))
        rec.reset_time()
        if ctx.graph is not None:
            self._log_graph(ctx.graph)

    def _log_graph(self, graph) -> None:
        import rerun as rr

        from cadon_viz.viz.colours import label_colours
        from cadon_viz.viz.layouts import edge_list, force_layout

        names = [str(n) for n in graph.names]
        W = np.asarray(graph.W, np.float64)
        pos = force_layout(W, 2) * 100.0
        labels = graph.labels if graph.labels is not None else [""] * len(names)
        colours, _ = label_colours([str(x) for x in labels])
        self.rec.log("graph", rr.GraphNodes(names, positions=pos, colors=colours,
                                            labels=names), static=True)
        edges = edge_list(W, threshold=0.0)
        self.rec.log("graph", rr.GraphEdges([(names[a], names[b]) for a, b in edges],
                                            graph_type="undirected"), static=True)

    # ---------------------------------------------------------------- descriptor colours

    def log_descriptor_colours(self, key: FrameKey, model: str, colours: np.ndarray) -> None:
        """Queues a frame's ``uint8 (H, W, 3)`` descriptor colours (once per frame and model)."""
        if (key, model) not in self._coloured:
            self._coloured.add((key, model))
            self._queue.put(("colours", (key, model, colours)))

    def log_mesh_colours(self, scene: str, model: str, mesh, colours: np.ndarray) -> None:
        """Queues a mesh (``recon.tsdf.Mesh``) with ``float (V, 3)`` descriptor colours."""
        if (scene, model) not in self._coloured:
            self._coloured.add((scene, model))
            self._queue.put(("mesh_colours", (scene, model, mesh, colours)))

    def _log_colours(self, key: FrameKey, model: str, colours: np.ndarray) -> None:
        import rerun as rr

        self.rec.set_time("frame", sequence=key[1])
        self.rec.log(f"scenes/{_entity(key[0])}/camera/descriptors/{_entity(model)}",
                     rr.Image(np.ascontiguousarray(colours)))
        self.rec.reset_time()

    def _log_mesh_colours(self, scene: str, model: str, mesh, colours: np.ndarray) -> None:
        import rerun as rr

        self.rec.log(f"scenes/{_entity(scene)}/mesh_descriptors/{_entity(model)}", rr.Mesh3D(
            vertex_positions=mesh.vertices.astype(np.float32),
            triangle_indices=mesh.triangles.astype(np.uint32),
            vertex_colors=np.round(np.clip(colours, 0, 1) * 255).astype(np.uint8)), static=True)

    # ---------------------------------------------------------------- clicks

    def log_matches(
        self, source: FrameKey, pixel: tuple[int, int], targets: list[FrameKey],
        results: list[MatchResult],
    ) -> None:
        """Queues one click's results (returns at once)."""
        self._queue.put(("matches", (source, pixel, list(targets), list(results))))

    def _log_matches(self, source, pixel, targets, results) -> None:
        import cv2
        import rerun as rr

        self._clicks += 1
        rec = self.rec
        rec.set_time("click", sequence=self._clicks)
        rec.log("matches/source", rr.Points2D([pixel], labels=[frame_label(source)]))
        index = {frame_label(k): i for i, k in enumerate(targets)}
        for r in results:
            base = f"matches/{_entity(r.model)}/t{index.get(r.target, 0) + 1}"
            ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(r.image, cv2.COLOR_RGB2BGR))
            if ok:
                rec.log(f"{base}/heatmap", rr.EncodedImage(contents=jpeg.tobytes(),
                                                           media_type="image/jpeg"))
            rec.log(base, rr.Points2D([r.uv], labels=[f"{r.model}: {r.target}"]))
            rec.log(f"{base}/distance", rr.Scalars(r.distance))
            if r.point_world is not None:
                rec.log(f"{base}/grasp", rr.Points3D([r.point_world], radii=0.01))

    # ---------------------------------------------------------------- thread

    def _drain(self) -> None:
        while True:
            item = self._queue.get()
            try:
                if item is _STOP:
                    return
                kind, payload = item
                if kind == "dataset":
                    self._log_dataset(payload)
                elif kind == "colours":
                    self._log_colours(*payload)
                elif kind == "mesh_colours":
                    self._log_mesh_colours(*payload)
                else:
                    self._log_matches(*payload)
            except Exception as e:  # noqa: BLE001 - logging must never take the app down
                print(f"rerun export: {type(e).__name__}: {e}")
            finally:
                self._queue.task_done()

    def flush(self) -> None:
        """Waits until everything queued is written."""
        self._queue.join()
        self.rec.flush()

    def close(self) -> None:
        """Writes what is queued and closes the file."""
        if self._thread.is_alive():
            self._queue.put(_STOP)
            self._thread.join()
        self.rec.flush()
        self.rec.disconnect()
