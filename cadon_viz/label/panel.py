"""The labelling panel: one enlarged frame on the wall; clicks place, move and select
keypoints; every edit goes through :class:`~cadon_viz.label.store.LabelStore` and the GUI
says "Saved #n" only after the store's fsynced write has returned.

Mouse workflow (see docs/labelling.md): pick an image (or Next to do), pick the object
(``Click: Pick object`` then click it, or the Object list), pick a keypoint name (the next
one still to do is chosen for you), click to place; click again to move; ``Select`` then
click a marker to work on an existing label; Toggle occluded, Delete, Accept (a simulation
label), Undo, Redo. Other browsers' edits appear within half a second (a journal watcher).

The Edit and History buttons (:mod:`~cadon_viz.label.edit_buttons`) and the keyboard
review (:mod:`~cadon_viz.label.review`) reach the panel only through the callables of
:class:`~cadon_viz.label.panel_hooks.PanelHooks`.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING

import numpy as np

from cadon_viz.data.errors import DatasetError
from cadon_viz.label import draw
from cadon_viz.label.context import LabelContext, Saved
from cadon_viz.label.edit_buttons import EditButtons
from cadon_viz.label.frame import (
    ImageKey,
    image_labels,
    instance_at,
    labelable_objects,
    labels_markdown,
    nearest_label,
    next_name,
    object_title,
    snap,
)
from cadon_viz.label.panel_hooks import PanelHooks
from cadon_viz.label.progress import progress_text, step_image
from cadon_viz.label.review import Review
from cadon_viz.label.simulation import SIMULATION
from cadon_viz.label.store import Label, LabelKey
from cadon_viz.viz.cache import frame_label
from cadon_viz.viz.cameras import matrix_to_wxyz
from cadon_viz.viz.image_plane import ImagePlane, ray_to_uv, wall_pose
from cadon_viz.viz.panels.base import Panel

if TYPE_CHECKING:
    import viser

    from cadon_viz.viz.context import AppContext

CELL = 1.0  # image width on the wall, metres
NONE = "(none)"
PLACE, PICK, SELECT = "Place", "Pick object", "Select"
GO = ("Prev", "Next", "Prev to do", "Next to do")


class LabelPanel(Panel):
    """The labelling panel of one client.

    Args:
        ctx: The app's shared state (the dataset).
        client: The browser tab.
        labels: The shared labelling state (store, schema).
    """

    def __init__(self, ctx: AppContext, client: viser.ClientHandle, labels: LabelContext):
        super().__init__(ctx, client, "label", "Labelling")
        self.labels = labels
        self.schema = labels.schema
        self.lock = threading.RLock()
        self.client_key = f"browser-{client.client_id}"
        self.images = labels.images()
        if not self.images:
            raise DatasetError(ctx.dataset.root, "no frames to label")
        self._by_title = {frame_label(k): k for k in self.images}
        self.image: ImageKey = ("", -1)
        self.object_id: int | None = None
        self.name: str | None = None
        self.mode = PLACE
        self.clicks = 0
        self.last_saved: Saved | None = None
        self.plane: ImagePlane | None = None
        self._objects: dict[str, int] = {}
        self._object_infos: list = []
        self._drawn: dict | None = None
        self._mask = self._rgb = None
        self._node = None
        hooks = self._hooks()
        with self.folder:
            self.progress_md = client.gui.add_markdown("")
            self.image_dd = client.gui.add_dropdown("Image", list(self._by_title))
            self.go = client.gui.add_button_group("Go", GO)
            self.object_dd = client.gui.add_dropdown("Object", [NONE])
            self.name_dd = client.gui.add_dropdown("Keypoint", [NONE])
            self.mode_bg = client.gui.add_button_group("Click", (PLACE, PICK, SELECT))
            self.mode_md = client.gui.add_markdown("")
            self.edits = EditButtons(client.gui, labels, hooks, self.client_key, self.lock)
            self.import_btn = client.gui.add_button("Import simulation labels")
            self.review = Review(client.gui, labels, hooks, self.client_key,
                                 self.images, self.lock)
            self.names_cb = client.gui.add_checkbox("Show names", True)
            self.annotator_txt = client.gui.add_text("Annotator", labels.annotator)
            self.status_md = client.gui.add_markdown("Click the image to label it.")
            self.list_md = client.gui.add_markdown("")
        self.image_dd.on_update(lambda _: self.open_image(self._by_title[self.image_dd.value]))
        self.go.on_click(lambda e: self.go_to(str(e.target.value)))
        self.object_dd.on_update(lambda _: self._object_chosen())
        self.name_dd.on_update(lambda _: self._name_chosen())
        self.mode_bg.on_click(lambda e: self.set_mode(str(e.target.value)))
        self.import_btn.on_click(lambda _: self.import_simulation())
        self.names_cb.on_update(lambda _: self._redraw(force=True))
        self.open_image(self.images[0])

    def _hooks(self) -> PanelHooks:
        """What the edit buttons and the keyboard review read from and ask of this panel."""
        def say(text: str) -> None:
            self.status_md.content = text

        return PanelHooks(
            image=lambda: self.image, target=lambda: self.target,
            object_id=lambda: self.object_id,
            image_size=lambda: (self.plane.width, self.plane.height),
            seen_objects=lambda: {o.instance_id for o in self._object_infos},
            annotator=self._annotator, write=self._write, saved=self._saved,
            status=lambda: self.status_md.content, say=say, go_to=self.go_to,
            open_image=self.open_image, select=self.select)

    # ----------------------------------------------------------------- selection

    @property
    def target(self) -> LabelKey | None:
        """The keypoint a Place click sets (None until an object and a name are chosen)."""
        if self.object_id is None or self.name is None:
            return None
        return LabelKey(self.image[0], self.image[1], self.object_id, self.name)

    def category(self, object_id: int | None = None) -> str | None:
        oid = self.object_id if object_id is None else object_id
        return next((o.category for o in self._object_infos if o.instance_id == oid), None)

    def open_image(self, image: ImageKey, object_id: int | None = None,
                   name: str | None = None) -> None:
        """Shows frame ``image``; selects ``object_id`` (default: first with keypoints to
        do) and ``name`` (default: its next keypoint to do)."""
        with self.lock:
            if image != self.image:
                self.image = image
                scene = self.ctx.dataset.scene(image[0])
                frame = scene.frame(image[1])
                self._rgb, self._mask = frame.rgb(), frame.instance_mask()
                self._object_infos = labelable_objects(scene, self.schema, self._mask)
                self._objects = {object_title(o): o.instance_id for o in self._object_infos}
                self._place_image()
                self.object_id = None
                self.image_dd.value = frame_label(image)
                self.object_dd.options = list(self._objects) or [NONE]
            if object_id is None and self.object_id is None and self._object_infos:
                done = image_labels(self.labels.store.labels(), image)
                object_id = next((o.instance_id for o in self._object_infos
                                  if len({k.name for k in done if k.object_id == o.instance_id})
                                  < len(self.schema.category(o.category).keypoints)),
                                 self._object_infos[0].instance_id)
            if object_id is not None:
                self.select(object_id, name)
            else:
                self._redraw(force=True)

    def select(self, object_id: int, name: str | None = None) -> None:
        """Chooses the object and keypoint name the next Place click labels."""
        with self.lock:
            category = self.category(object_id)
            if category is None:
                return
            names = self.schema.category(category).keypoints
            self.object_id = object_id
            title = next(t for t, i in self._objects.items() if i == object_id)
            self.object_dd.value = title
            if self.name_dd.options != names:
                self.name_dd.options = names
            done = {k.name for k in image_labels(self.labels.store.labels(), self.image)
                    if k.object_id == object_id}
            self.name = name if name in names else next_name(names, done)
            self.name_dd.value = self.name
            self._redraw(force=True)

    def _object_chosen(self) -> None:
        oid = self._objects.get(self.object_dd.value)
        if oid is not None and oid != self.object_id:
            self.select(oid)

    def _name_chosen(self) -> None:
        value = self.name_dd.value
        category = self.category()
        # a browser's late echo of the previous object's name is not a choice
        if category is None or value not in self.schema.category(category).keypoints:
            return
        if value != self.name:
            self.name = value
            self._redraw(force=True)

    def set_mode(self, mode: str) -> None:
        with self.lock:
            self.mode = mode
            self._show_mode()

    def go_to(self, which: str) -> None:
        """Prev / Next image, or the previous / next one with keypoints to do."""
        direction = -1 if which.startswith("Prev") else 1
        target = step_image(self.labels.progress(), self.image, direction, "to do" in which)
        if target is None:
            self.status_md.content = f"No {'image' if 'to do' not in which else 'image to do'} "\
                                     f"{'before' if direction < 0 else 'after'} this one."
        else:
            self.open_image(target)

    # ----------------------------------------------------------------- clicks

    def _on_click(self, event) -> None:
        if self.plane is None:
            return
        uv = ray_to_uv(self.plane, np.asarray(event.ray_origin), np.asarray(event.ray_direction))
        if uv is not None:
            self.click(*uv)

    def click(self, u: float, v: float) -> None:
        """What a click on image pixel ``(u, v)`` does in the current mode."""
        with self.lock:
            at = snap(u, v, self.plane.width, self.plane.height)
            if at is None:
                return
            self.clicks += 1
            if self.mode == PICK:
                self.pick(*at)
            elif self.mode == SELECT:
                self.select_at(*at)
            else:
                self.place(*at)

    def place(self, u: float, v: float) -> None:
        """Places (or moves) the selected keypoint at ``(u, v)``; then, after a new one,
        chooses the object's next keypoint to do."""
        with self.lock:
            key = self.target
            if key is None:
                self.status_md.content = "Pick an object first (Click: Pick object)."
                return
            before = self.labels.store.get(key)
            visibility = before.visibility if before is not None else 2
            label = Label(self.category(), u, v, visibility, self._annotator())
            try:
                self.labels.store.apply(key, label, self.client_key)
            except (OSError, DatasetError) as e:  # names the click, so a retry's answer shows
                self.status_md.content = f"**NOT saved** (click {self.clicks}): {e}"
                return
            if before is None:  # go on with the object's next keypoint to do
                done = {k.name for k in image_labels(self.labels.store.labels(), self.image)
                        if k.object_id == key.object_id}
                self.name = next_name(self.schema.category(label.category).keypoints, done,
                                      key.name)
                self.name_dd.value = self.name
            verb = "placed" if before is None else "moved"
            self._saved(f"{verb} `{key.name}` of #{key.object_id} at ({u:.1f}, {v:.1f})")
            if before is not None and before.annotator == SIMULATION:
                self.review.select_next(key)  # a moved proposal is reviewed: go on

    def pick(self, u: float, v: float) -> None:
        """Selects the object under ``(u, v)`` and returns to Place mode."""
        with self.lock:
            oid = instance_at(self._mask, u, v)
            if self.category(oid) is None:
                what = "background" if oid == 0 else f"instance {oid}, not in the schema"
                self.status_md.content = f"Click {self.clicks} picked ({u:.1f}, {v:.1f}): {what}."
                return
            self.mode = PLACE
            self.status_md.content = f"Click {self.clicks} picked ({u:.1f}, {v:.1f}): #{oid}."
            self.select(oid)

    def select_at(self, u: float, v: float) -> None:
        """Selects the label nearest ``(u, v)`` (so that Place moves it)."""
        with self.lock:
            radius = max(3.0, 0.04 * self.plane.width)
            key = nearest_label(image_labels(self.labels.store.labels(), self.image), u, v,
                                radius)
            if key is None:
                self.status_md.content = f"No label within {radius:.0f} px of ({u:.1f}, {v:.1f})."
                return
            self.mode = PLACE
            self.status_md.content = f"Selected `{key.name}` of #{key.object_id}: click to "\
                                     "move it, or Toggle occluded / Delete / Accept."
            self.select(key.object_id, key.name)

    # ----------------------------------------------------------------- edits

    def _annotator(self) -> str:
        return self.annotator_txt.value.strip() or self.labels.annotator

    def _write(self, key: LabelKey, label: Label | None, text: str) -> bool:
        """Applies one edit; says "Saved" only once the store's write has returned."""
        try:
            self.labels.store.apply(key, label, self.client_key)
        except (OSError, DatasetError) as e:
            self.status_md.content = f"**NOT saved**: {e}"
            return False
        self._saved(text)
        return True

    def _saved(self, text: str) -> None:
        self.last_saved = self.labels.saved(text)
        self.status_md.content = f"**Saved #{self.last_saved.serial}**: {text}"
        self._redraw(force=True)

    def import_simulation(self) -> None:
        """Adds the simulated keypoints of this frame where it has no label yet."""
        self.review.import_proposals()

    # ----------------------------------------------------------------- drawing

    def _place_image(self) -> None:
        h, w = self._rgb.shape[:2]
        self.plane = ImagePlane(w, h, CELL, wall_pose(0.0, 0.0))
        if self._node is not None:
            self._node.remove()
        T = self.plane.T_world_plane
        self._node = self.client.scene.add_image(
            self.node("image"), self._rgb, CELL, self.plane.render_height, format="png",
            wxyz=matrix_to_wxyz(T[:3, :3]), position=tuple(T[:3, 3]))
        self._node.on_click(self._on_click)
        self._drawn = None
        if self.root.visible:
            self.on_show()

    def refresh(self) -> None:
        """Redraws if this image's labels changed (called by the journal watcher)."""
        self._redraw()

    def _redraw(self, force: bool = False) -> None:
        with self.lock:
            labels = image_labels(self.labels.store.labels(), self.image)
            if not force and labels == self._drawn:
                self.progress_md.content = progress_text(self.labels.progress(), self.image)
                return
            self._drawn = labels
            picture = draw.render(self._rgb, labels, self.schema, instance_mask=self._mask,
                                  selected_object=self.object_id, selected=self.target,
                                  names=self.names_cb.value)
            with self.client.atomic():
                self._node.image = picture
                self.progress_md.content = progress_text(self.labels.progress(), self.image)
                self.list_md.content = labels_markdown(labels, self._object_infos, self.schema,
                                                       self.object_id)
                self._show_mode()
            self.client.flush()

    def _show_mode(self) -> None:
        target = (f"`{self.name}` of #{self.object_id}" if self.target
                  else "nothing (pick an object)")
        what = {PLACE: f"places / moves {target}", PICK: "picks the object under it",
                SELECT: "selects the nearest label"}[self.mode]
        self.mode_md.content = f"Click mode **{self.mode}**: a click {what}."

    def on_show(self) -> None:
        height = CELL if self.plane is None else self.plane.render_height
        self.face(0.0, 0.0, CELL, height)
