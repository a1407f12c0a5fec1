"""Keyboard review of proposed (simulation) keypoints: one key press per proposal.

The panel gains a *Review* row of buttons and a small script in the page that turns key
presses into clicks on them (and on the panel's other buttons), so every key goes the
same way as a mouse click and is journalled the same way:

=================  ===============================================================
Enter or Space     accept the selected proposal and select the next one
Delete, Backspace  delete it and select the next one
or x
arrow keys         move the selected keypoint by one image pixel
click the image    move it to the click (a moved proposal then selects the next)
s                  skip: select the next proposal without deciding
o                  toggle occluded
z / y              undo / redo
i                  add this frame's simulation labels as proposals
n / p              next / previous image
=================  ===============================================================

After the last proposal of an image the next image that has proposals opens. Keys
typed into a text field (the annotator's name) are left alone.
"""

from __future__ import annotations

import html
import threading
from collections.abc import Sequence

from cadon_viz.data.errors import DatasetError
from cadon_viz.label.context import LabelContext
from cadon_viz.label.frame import ImageKey, image_labels
from cadon_viz.label.panel_hooks import PanelHooks
from cadon_viz.label.schema import Schema
from cadon_viz.label.simulation import SIMULATION, sim_labels
from cadon_viz.label.store import Edit, Label, LabelKey

ACCEPT, DELETE, SKIP, NEXT_IMAGE = "Accept & next", "Delete & next", "Skip", "Next image"
NUDGES = {"←": (-1.0, 0.0), "→": (1.0, 0.0), "↑": (0.0, -1.0), "↓": (0.0, 1.0)}
KEYS = {  # KeyboardEvent.key -> the button it clicks
    "Enter": ACCEPT, " ": ACCEPT, "Delete": DELETE, "Backspace": DELETE, "x": DELETE,
    "s": SKIP, "n": NEXT_IMAGE, "p": "Prev", "o": "Toggle occluded", "z": "Undo",
    "y": "Redo", "i": "Import simulation labels", "ArrowLeft": "←", "ArrowRight": "→",
    "ArrowUp": "↑", "ArrowDown": "↓",
}
HELP = ("**Keys**: Enter accept & next · Delete/x delete & next · arrows move 1 px · "
        "click moves · s skip · o occluded · z undo · y redo · i import proposals · "
        "n/p next/previous image")
# a 1x1 transparent GIF: its onload runs once the panel's HTML is in the page
_PIXEL = "data:image/gif;base64,R0lGODlhAQABAIAAAAAAAP///yH5BAEAAAAALAAAAAABAAEAAAIBRAA7"


def key_script(keys: dict[str, str]) -> str:
    """JavaScript that clicks the button named ``keys[event.key]`` on each key press
    (installed once per page; keys in text fields and with Ctrl/Alt/Meta are ignored)."""
    table = ",".join(f"{_js(k)}:{_js(v)}" for k, v in keys.items())
    return (
        "if(!window.cadonKeys){window.cadonKeys={" + table + "};"
        "window.addEventListener('keydown',function(e){"
        "var t=e.target,n=t&&t.tagName;"
        "if(n==='INPUT'||n==='TEXTAREA'||n==='SELECT'||(t&&t.isContentEditable))return;"
        "if(e.ctrlKey||e.altKey||e.metaKey)return;"
        "var name=window.cadonKeys[e.key];if(!name)return;"
        "var b=Array.prototype.find.call(document.querySelectorAll('button'),"
        "function(x){return x.textContent.trim()===name;});"
        "if(!b)return;e.preventDefault();e.stopImmediatePropagation();b.click();},true);}"
    )


def key_html(keys: dict[str, str] = KEYS) -> str:
    """The panel HTML that installs :func:`key_script` in the page."""
    return (f'<img alt="" width="1" height="1" style="position:absolute;opacity:0" '
            f'src="{_PIXEL}" onload="{html.escape(key_script(keys), quote=True)}">')


def _js(text: str) -> str:
    return "'" + text.replace("\\", "\\\\").replace("'", "\\'") + "'"


def review_order(labels: dict[LabelKey, Label], schema: Schema) -> list[LabelKey]:
    """Keys of one frame in review order: by object, then the schema's keypoint order."""
    def rank(key: LabelKey) -> tuple[int, int, str]:
        try:
            names = schema.category(labels[key].category).keypoints
            index = names.index(key.name) if key.name in names else len(names)
        except KeyError:
            index = 1 << 20
        return key.object_id, index, key.name

    return sorted(labels, key=rank)


def next_proposal(labels: dict[LabelKey, Label], schema: Schema,
                  after: LabelKey | None) -> LabelKey | None:
    """The first simulation label after ``after`` in :func:`review_order` (wrapping)."""
    order = review_order(labels, schema)
    start = order.index(after) + 1 if after in order else 0
    for i in range(len(order)):
        key = order[(start + i) % len(order)]
        if labels[key].annotator == SIMULATION and key != after:
            return key
    return None


def next_image_with_proposals(labels: dict[LabelKey, Label], images: list[ImageKey],
                              current: ImageKey) -> ImageKey | None:
    """The first image after ``current`` (wrapping) holding a simulation label."""
    pending = {(k.scene, k.frame) for k, v in labels.items() if v.annotator == SIMULATION}
    start = images.index(current) + 1 if current in images else 0
    for i in range(len(images)):
        image = images[(start + i) % len(images)]
        if image in pending and image != current:
            return image
    return None


def proposals(sims: dict[LabelKey, Label], have: dict[LabelKey, Label],
              seen: set[int]) -> dict[LabelKey, Label]:
    """The simulation labels to propose: those of objects ``seen`` in the frame (an object
    hidden there has nothing to review, and the panel cannot select it) that have no
    label yet, in key order."""
    return {k: v for k, v in sorted(sims.items()) if k not in have and k.object_id in seen}


class Review:
    """The review controls of one panel (see the module docstring).

    Args:
        gui: The browser tab's GUI (``client.gui``), where the controls are added.
        labels: The shared labelling state (dataset, schema, store).
        panel: What the review reads from and asks of its panel.
        client_key: Who imported proposals are journalled for.
        images: Every frame offered, in order.
        lock: The panel's lock, held through each decision.
    """

    def __init__(self, gui, labels: LabelContext, panel: PanelHooks, client_key: str,
                 images: Sequence[ImageKey], lock: threading.RLock):
        self.labels = labels
        self.panel = panel
        self.client_key = client_key
        self.images = list(images)
        self.lock = lock
        self.buttons = gui.add_button_group("Review", (ACCEPT, DELETE, SKIP, NEXT_IMAGE))
        self.nudge = gui.add_button_group("Move 1 px", tuple(NUDGES))
        self.help = gui.add_markdown(HELP)
        self.current = gui.add_markdown("")
        self.key: LabelKey | None = None  # the proposal last announced
        self.keys = gui.add_html(key_html())
        self.buttons.on_click(lambda e: self.act(str(e.target.value)))
        self.nudge.on_click(lambda e: self.move_by(*NUDGES[str(e.target.value)]))

    def act(self, action: str) -> None:
        p, store = self.panel, self.labels.store
        with self.lock:
            if action == NEXT_IMAGE:
                p.go_to("Next")
                self.select_next(None)
                return
            key = self.reviewed_key()
            label = store.get(key) if key is not None else None
            if action == ACCEPT and label is not None and label.annotator == SIMULATION:
                if not p.write(key, Label(label.category, label.u, label.v, label.visibility,
                                          p.annotator()), f"accepted `{key.name}`"):
                    return
            elif action == DELETE and label is not None:
                if not p.write(key, None, f"deleted `{key.name}` of #{key.object_id}"):
                    return
            self.select_next(key)

    def reviewed_key(self) -> LabelKey | None:
        """The selected proposal, else the announced one (while a dropdown settles after
        the last key), else the selected keypoint."""
        target = self.panel.target()
        for key in (target, self.key):
            label = self.labels.store.get(key) if key is not None else None
            if label is not None and label.annotator == SIMULATION \
                    and (key.scene, key.frame) == self.panel.image():
                return key
        return target

    def move_by(self, du: float, dv: float) -> None:
        """Moves the selected keypoint by ``(du, dv)`` pixels (kept inside the image)."""
        p = self.panel
        with self.lock:
            key = p.target()
            label = self.labels.store.get(key) if key is not None else None
            if label is None:
                p.say("The selected keypoint has no label to move.")
                return
            width, height = p.image_size()
            u = min(max(label.u + du, -0.5), width - 0.6)
            v = min(max(label.v + dv, -0.5), height - 0.6)
            p.write(key, Label(label.category, u, v, label.visibility, p.annotator()),
                    f"moved `{key.name}` of #{key.object_id} to ({u:.1f}, {v:.1f})")

    def import_proposals(self) -> None:
        """Adds this frame's simulation labels as proposals where it has no label yet,
        then selects the first proposal of the chosen object."""
        p, store = self.panel, self.labels.store
        with self.lock:
            image = p.image()
            try:
                sims = sim_labels(self.labels.dataset.scene(image[0]), image[1],
                                  self.labels.schema)
            except DatasetError as e:
                p.say(f"No simulation labels here: {e}")
                return
            have = image_labels(store.labels(), image)
            new = [Edit(k, v, self.client_key) for k, v in
                   proposals(sims, have, p.seen_objects()).items()]
            try:
                store.apply_many(new)
            except (OSError, DatasetError) as e:
                p.say(f"**NOT saved**: {e}")
                return
            p.saved(f"imported {len(new)} simulation labels (kept {len(have)} existing); "
                    "review them: Enter accepts, x deletes, a click moves")
            self.select_first(p.object_id())

    def select_first(self, object_id: int | None) -> None:
        """Selects the first proposal of ``object_id`` (else of the image), if any."""
        schema = self.labels.schema
        labels = self.labels.store.labels()
        here = image_labels(labels, self.panel.image())
        mine = {k: v for k, v in here.items() if k.object_id == object_id}
        key = next_proposal(mine, schema, None) or next_proposal(here, schema, None)
        if key is not None:
            self.panel.select(key.object_id, key.name)
            self.announce(key, self.labels.store.labels())

    def select_next(self, after: LabelKey | None) -> None:
        """Selects the next proposal of this image, else opens the next image with one."""
        p, schema = self.panel, self.labels.schema
        labels = self.labels.store.labels()
        here = image_labels(labels, p.image())
        key = next_proposal(here, schema, after)
        if key is None:
            image = next_image_with_proposals(labels, self.images, p.image())
            if image is None:  # keep the "Saved" of the last decision in view
                p.say(f"{p.status()} · No proposals left to review.")
                self.current.content = "No proposals left to review."
                return
            p.open_image(image)
            here = image_labels(labels, image)
            key = next_proposal(here, schema, None)
        p.select(key.object_id, key.name)
        self.announce(key, labels)

    def announce(self, key: LabelKey, labels: dict[LabelKey, Label]) -> None:
        """Says which proposal the next key decides, and how many are left."""
        self.key = key
        left = sum(v.annotator == SIMULATION for v in labels.values())
        self.current.content = f"Reviewing `{key.name}` of #{key.object_id}: {left} " \
                               "proposals left."
