"""The base of the panels: a client-scoped GUI folder and scene root, shown one at a time,
and the camera moves a panel makes when it is shown."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from cadon_viz.viz.cameras import fit_view

if TYPE_CHECKING:
    import viser

    from cadon_viz.viz.context import AppContext


class Panel:
    """Base of the panels: a client-scoped GUI folder and scene root, shown one at a time.

    Args:
        ctx: Shared app state.
        client: The browser tab this panel belongs to.
        key: Scene-tree root name (``/key``).
        title: Folder title in the control panel.
    """

    def __init__(self, ctx: AppContext, client: viser.ClientHandle, key: str, title: str):
        self.ctx = ctx
        self.client = client
        self.key = key
        self.folder = client.gui.add_folder(title)
        self.root = client.scene.add_frame(f"/{key}", show_axes=False)

    def node(self, name: str) -> str:
        """Scene-tree path of a node of this panel."""
        return f"/{self.key}/{name}"

    def set_visible(self, visible: bool) -> None:
        self.folder.visible = visible
        self.root.visible = visible

    def on_show(self) -> None:
        """Called when the panel becomes the visible one (e.g. to aim the camera)."""

    def face(self, centre_x: float, centre_z: float, width: float, height: float,
             y: float = 0.0) -> None:
        """Looks face on (from -y, +z up) at a ``width x height`` wall region."""
        camera = self.client.camera
        aspect = camera.aspect if camera.image_width > 0 else 1.6
        vfov = camera.fov if camera.fov > 0 else np.deg2rad(50)
        distance, shift = fit_view(width, height, vfov, aspect)
        target = np.array([centre_x + shift, y, centre_z])
        self.look(target - np.array([0.0, distance, 0.0]), target)

    def look(self, position: np.ndarray, target: np.ndarray, up=(0.0, 0.0, 1.0)) -> None:
        """Points this client's camera at ``target`` from ``position``."""
        camera = self.client.camera
        with self.client.atomic():
            camera.up_direction = tuple(float(x) for x in up)
            camera.position = tuple(float(x) for x in position)
            camera.look_at = tuple(float(x) for x in target)
