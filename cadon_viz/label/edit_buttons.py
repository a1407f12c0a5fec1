"""The labelling panel's Edit and History buttons: Toggle occluded, Delete, Accept and
Accept object on the selected keypoint, and Undo / Redo of this browser's own edits
(:meth:`~cadon_viz.label.store.LabelStore.undo`)."""

from __future__ import annotations

import threading
from collections.abc import Callable

from cadon_viz.data.errors import DatasetError
from cadon_viz.label.context import LabelContext
from cadon_viz.label.frame import image_labels
from cadon_viz.label.panel_hooks import PanelHooks
from cadon_viz.label.simulation import SIMULATION
from cadon_viz.label.store import Label, LabelKey
from cadon_viz.viz.cache import frame_label

EDITS = ("Toggle occluded", "Delete", "Accept", "Accept object")
HISTORY = ("Undo", "Redo")


class EditButtons:
    """The Edit and History button rows of one panel.

    Args:
        gui: The browser tab's GUI (``client.gui``), where the buttons are added.
        labels: The shared labelling state (the store).
        panel: What the buttons read from and ask of their panel.
        client_key: Whose edits Undo and Redo step through.
        lock: The panel's lock, held through each edit.
    """

    def __init__(self, gui, labels: LabelContext, panel: PanelHooks, client_key: str,
                 lock: threading.RLock):
        self.labels = labels
        self.panel = panel
        self.client_key = client_key
        self.lock = lock
        self.edit_bg = gui.add_button_group("Edit", EDITS)
        self.history_bg = gui.add_button_group("History", HISTORY)
        self.edit_bg.on_click(lambda e: self.edit(str(e.target.value)))
        self.history_bg.on_click(lambda e: self.undo() if e.target.value == "Undo"
                                 else self.redo())

    def edit(self, action: str) -> None:
        """One of :data:`EDITS` on the selected keypoint (Accept object: on its object)."""
        p = self.panel
        with self.lock:
            key = p.target()
            label = self.labels.store.get(key) if key is not None else None
            if action == "Accept object":
                self.accept_object()
            elif label is None:
                p.say("The selected keypoint has no label yet.")
            elif action == "Delete":
                p.write(key, None, f"deleted `{key.name}` of #{key.object_id}")
            elif action == "Toggle occluded":
                vis = 1 if label.visibility == 2 else 2
                p.write(key, Label(label.category, label.u, label.v, vis, p.annotator()),
                        f"`{key.name}` of #{key.object_id} is now "
                        f"{'occluded' if vis == 1 else 'visible'}")
            elif action == "Accept":
                p.write(key, Label(label.category, label.u, label.v, label.visibility,
                                   p.annotator()), f"accepted `{key.name}`")

    def accept_object(self) -> None:
        """Makes every simulation label of the selected object the annotator's own."""
        p = self.panel
        with self.lock:
            object_id = p.object_id()
            mine = image_labels(self.labels.store.labels(), p.image())
            todo = {k: v for k, v in mine.items()
                    if k.object_id == object_id and v.annotator == SIMULATION}
            for key, label in sorted(todo.items()):
                if not p.write(key, Label(label.category, label.u, label.v,
                                          label.visibility, p.annotator()),
                               f"accepted `{key.name}`"):
                    return
            if todo:
                p.saved(f"accepted {len(todo)} simulation labels of #{object_id}")
            else:
                p.say("No simulation labels on this object.")

    def undo(self) -> None:
        self._history(self.labels.store.undo, "undid")

    def redo(self) -> None:
        self._history(self.labels.store.redo, "redid")

    def _history(self, step: Callable[[str], LabelKey | None], verb: str) -> None:
        p = self.panel
        with self.lock:
            try:
                key = step(self.client_key)
            except (OSError, DatasetError) as e:
                p.say(f"**NOT saved**: {e}")
                return
            if key is None:
                p.say(f"Nothing to {verb[:-1]}o.")
                return
            p.open_image((key.scene, key.frame), key.object_id, key.name)
            p.saved(f"{verb} the edit of `{key.name}` of #{key.object_id} "
                    f"({frame_label((key.scene, key.frame))})")
