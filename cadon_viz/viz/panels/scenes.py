"""Scenes panel: a scene's TSDF mesh, its camera frustums with their images, and one
frame's point cloud and object mask, picked with a slider; the mesh, cloud and frame
in their colours or in a model's descriptor colours (each vertex the mean descriptor
colour of the frames that see it, :mod:`cadon_viz.recon.vertex_colours`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from cadon_viz.geometry import depth_to_points
from cadon_viz.viz.cameras import frustum_params, matrix_to_wxyz
from cadon_viz.viz.drawing import blend
from cadon_viz.viz.panels.base import Panel

if TYPE_CHECKING:
    import viser

    from cadon_viz.viz.context import AppContext

THUMB_WIDTH = 160
# What a software-rendered browser (no GPU) draws at interactive rates; full-size
# TSDF meshes (30k-100k triangles) are simplified for display only.
MESH_TRIANGLES = 40_000
MASK_TINT = np.array([255, 40, 40], np.uint8)
PICTURE = "picture (RGB)"
DESCRIPTORS = "descriptors: "  # + model name


def colour_options(models: list[str]) -> list[str]:
    """The ``Colour by`` choices: the pictures, then each model's descriptor colours."""
    return [PICTURE, *(DESCRIPTORS + name for name in models)]


def thumbnail(image: np.ndarray, width: int = THUMB_WIDTH) -> np.ndarray:
    """A copy of ``image`` at most ``width`` pixels wide (area resampling)."""
    import cv2

    h, w = image.shape[:2]
    if w <= width:
        return np.ascontiguousarray(image)
    return cv2.resize(image, (width, max(1, round(h * width / w))), interpolation=cv2.INTER_AREA)


def mask_overlay(rgb: np.ndarray, mask: np.ndarray, alpha: float = 0.5) -> np.ndarray:
    """``rgb`` with the object mask tinted red."""
    tint = np.broadcast_to(MASK_TINT, rgb.shape)
    mixed = blend(rgb, np.ascontiguousarray(tint), alpha)
    return np.where(mask[..., None], mixed, rgb)


def frame_cloud(
    rgb: np.ndarray, depth: np.ndarray, mask: np.ndarray, K: np.ndarray, T: np.ndarray,
    stride: int = 2, tint_mask: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """World points and colours of a frame's valid depth, every ``stride``-th pixel."""
    points = depth_to_points(np.asarray(depth, np.float64), K, T).reshape(*depth.shape, 3)
    colours = mask_overlay(rgb, mask) if tint_mask else rgb
    points = points[::stride, ::stride].reshape(-1, 3)
    colours = colours[::stride, ::stride].reshape(-1, 3)
    keep = np.isfinite(points).all(axis=1)
    return points[keep].astype(np.float32), colours[keep]


class ScenesPanel(Panel):
    """The Scenes panel of one client."""

    def __init__(self, ctx: AppContext, client: viser.ClientHandle):
        super().__init__(ctx, client, "scenes", "Scenes")
        names = [s.name for s in ctx.dataset]
        with self.folder:
            self.scene_dropdown = client.gui.add_dropdown("Scene", names, initial_value=names[0])
            self.slider = client.gui.add_slider("Frame", 0, 1, 1, 0)
            self.show_cloud = client.gui.add_checkbox("Point cloud", True)
            self.show_mask = client.gui.add_checkbox("Tint object mask", True)
            self.show_frustums = client.gui.add_checkbox("Camera frustums", True)
            self.colour_dropdown = client.gui.add_dropdown(
                "Colour by", colour_options([m.name for m in ctx.models]), initial_value=PICTURE)
            self.status = client.gui.add_markdown("")
            self.preview = client.gui.add_image(np.zeros((4, 4, 3), np.uint8), label="Frame")
        self.scene_name = ""
        self.frame_index = -1
        self._frustums: list[viser.CameraFrustumHandle] = []
        self._center = np.zeros(3)
        self.colour_model: str | None = None  # None: the pictures' own colours
        self._mesh_status = ""
        self.colour_dropdown.on_update(lambda _: self.set_colours(self._colour_choice()))
        self.show_frustums.on_update(lambda _: self._show_frustums())
        self.scene_dropdown.on_update(lambda _: self.select_scene(self.scene_dropdown.value))
        self.slider.on_update(lambda _: self.select_frame(int(self.slider.value)))
        self.show_cloud.on_update(lambda _: self.select_frame(int(self.slider.value), True))
        self.show_mask.on_update(lambda _: self.select_frame(int(self.slider.value), True))
        self.select_scene(names[0])

    def _show_frustums(self) -> None:
        with self.client.atomic():
            for handle in self._frustums:
                handle.visible = bool(self.show_frustums.value)

    def _colour_choice(self) -> str | None:
        value = str(self.colour_dropdown.value)
        return value[len(DESCRIPTORS):] if value.startswith(DESCRIPTORS) else None

    def set_colours(self, model: str | None) -> None:
        """Colours mesh, cloud and frame by ``model``'s descriptors (None: the pictures)."""
        if model is not None and model not in self.ctx.descriptors.models:
            raise ValueError(f"unknown model {model!r}")
        label = PICTURE if model is None else DESCRIPTORS + model
        if self.colour_dropdown.value != label:
            self.colour_dropdown.value = label  # fires a no-op set_colours
        if model == self.colour_model:
            return
        self.colour_model = model
        mesh = self.ctx.mesh(self.scene_name, MESH_TRIANGLES)
        if mesh is not None:
            self._add_mesh(mesh)
        self.select_frame(self.frame_index, force=True)

    def select_scene(self, name: str) -> None:
        """Shows scene ``name``: mesh, frustums and its first frame."""
        if name == self.scene_name:
            return
        scene = self.ctx.dataset.scene(name)
        self.scene_name = name
        if self.scene_dropdown.value != name:
            self.scene_dropdown.value = name
        for f in self._frustums:
            f.remove()
        self._frustums = []
        full = self.ctx.mesh(name)
        mesh = self.ctx.mesh(name, MESH_TRIANGLES)
        if mesh is None:
            self.client.scene.add_frame(self.node("mesh"), show_axes=False)
            self.status.content = (
                f"**No mesh for `{name}`.** Build it with "
                f"`cadon-viz reconstruct {self.ctx.dataset.root} --scene {name}`."
            )
        else:
            self._add_mesh(mesh)
            shown = "" if mesh is full else f", shown with {len(mesh.triangles):,}"
            self._mesh_status = (f"`{name}`: {len(scene)} frames, mesh with "
                                 f"{len(full.triangles):,} triangles{shown}")
            self.status.content = self._mesh_status + self._colour_status()
        positions = []
        for i, frame in enumerate(scene.frames):
            fov, aspect = frustum_params(frame.K, frame.width, frame.height)
            rec = self.ctx.frames.get((name, frame.index))
            T = rec.T_world_camera
            positions.append(T[:3, 3])
            handle = self.client.scene.add_camera_frustum(
                self.node(f"frustums/{i}"), fov=fov, aspect=aspect, scale=0.08,
                image=thumbnail(rec.rgb), format="jpeg", jpeg_quality=80,
                wxyz=matrix_to_wxyz(T[:3, :3]), position=T[:3, 3], color=(60, 60, 60),
                thickness=0.003, visible=bool(self.show_frustums.value),
            )
            handle.on_click(lambda _, k=i: self.select_frame(k))
            self._frustums.append(handle)
        if mesh is not None:
            self._center = (mesh.vertices.min(axis=0) + mesh.vertices.max(axis=0)) / 2
        else:
            first = self.ctx.frames.get((name, scene.frames[0].index))
            pts, _ = frame_cloud(first.rgb, first.depth, first.mask, first.K,
                                 first.T_world_camera, stride=4)
            self._center = np.median(pts, axis=0) if len(pts) else np.zeros(3)
        self._camera_eye = np.mean(positions[:2], axis=0)  # between two frustums
        self.slider.max = max(1, len(scene) - 1)
        self.slider.disabled = len(scene) < 2
        self.frame_index = -1
        self.slider.value = 0
        self.select_frame(0, force=True)
        if self.root.visible:
            self.on_show()

    def _colour_status(self) -> str:
        if self.colour_model is None:
            return ""
        return (f"; coloured by **{self.colour_model}**'s descriptors (each vertex: the mean "
                "descriptor colour of the frames that see it)")

    def _add_mesh(self, mesh) -> None:
        import trimesh

        fused = mesh.colors
        if self.colour_model is not None:
            self.status.content = f"Colouring the mesh by {self.colour_model}'s descriptors..."
            fused = self.ctx.descriptors.mesh_colours(self.scene_name, self.colour_model,
                                                      mesh.vertices)
            if self.ctx.rerun is not None:
                self.ctx.rerun.log_mesh_colours(self.scene_name, self.colour_model, mesh, fused)
            self.status.content = self._mesh_status + self._colour_status()
        colours = np.round(np.clip(fused, 0, 1) * 255).astype(np.uint8)
        tm = trimesh.Trimesh(mesh.vertices, mesh.triangles, vertex_colors=colours, process=False)
        self.client.scene.add_mesh_trimesh(self.node("mesh"), tm)

    def select_frame(self, position: int, force: bool = False) -> None:
        """Shows frame number ``position`` (0-based, in file order) of the current scene."""
        scene = self.ctx.dataset.scene(self.scene_name)
        position = int(np.clip(position, 0, len(scene) - 1))
        if position == self.frame_index and not force:
            return
        self.frame_index = position
        if int(self.slider.value) != position:
            self.slider.value = position
        frame = scene.frames[position]
        rec = self.ctx.frames.get((scene.name, frame.index))
        for i, handle in enumerate(self._frustums):
            handle.color = (255, 60, 30) if i == position else (60, 60, 60)
        picture = rec.rgb
        if self.colour_model is not None:
            picture = self.ctx.descriptors.colours(rec.key, self.colour_model)
            if self.ctx.rerun is not None:
                self.ctx.rerun.log_descriptor_colours(rec.key, self.colour_model, picture)
        pts, cols = frame_cloud(picture, rec.depth, rec.mask, rec.K, rec.T_world_camera,
                                tint_mask=bool(self.show_mask.value))
        self.client.scene.add_point_cloud(
            self.node("cloud"), pts, cols, point_size=0.003, point_shape="circle",
            visible=bool(self.show_cloud.value),
        )
        shown = mask_overlay(picture, rec.mask) if self.show_mask.value else picture
        self.preview.image = thumbnail(shown, 320)
        label = rec.label if self.colour_model is None else f"{rec.label}, {self.colour_model}"
        self.preview.label = f"{label} (mask tinted red)" if self.show_mask.value else label

    def on_show(self) -> None:
        eye = self._camera_eye
        target = self._center
        direction = eye - target
        self.look(target + direction * 1.5 + np.array([0.0, 0.0, 0.2 * np.linalg.norm(direction)]),
                  target)
