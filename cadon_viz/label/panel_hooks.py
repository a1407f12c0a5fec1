"""What the labelling panel hands the controls it delegates to: callables that read its
selection and ask it to write, report or show something, so that those controls never
import the panel."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from cadon_viz.label.frame import ImageKey
from cadon_viz.label.store import Label, LabelKey


@dataclass(frozen=True)
class PanelHooks:
    """What the panel's helpers (:class:`~cadon_viz.label.review.Review`,
    :class:`~cadon_viz.label.edit_buttons.EditButtons`) read from and ask of it.

    Attributes:
        image: The frame shown.
        target: The selected keypoint (None until an object and a name are chosen).
        object_id: The selected object (None before one is chosen).
        image_size: ``(width, height)`` of the frame shown, in pixels.
        seen_objects: Ids of the objects the frame shows.
        annotator: Who the panel's edits are recorded for.
        write: Applies one edit (a None label deletes) and says "Saved"; False when it was
            refused (the panel then says why).
        saved: Says "Saved" for edits already applied, and redraws.
        status: The text of the status line.
        say: Replaces the status line.
        go_to: Goes to the Prev / Next image (the panel's Go buttons).
        open_image: Shows a frame: ``open_image(image, object_id=None, name=None)``
            (None: the first object and name still to do).
        select: Chooses the object and keypoint name (None: the next to do).
    """

    image: Callable[[], ImageKey]
    target: Callable[[], LabelKey | None]
    object_id: Callable[[], int | None]
    image_size: Callable[[], tuple[int, int]]
    seen_objects: Callable[[], set[int]]
    annotator: Callable[[], str]
    write: Callable[[LabelKey, Label | None, str], bool]
    saved: Callable[[str], None]
    status: Callable[[], str]
    say: Callable[[str], None]
    go_to: Callable[[str], None]
    open_image: Callable[..., None]
    select: Callable[[int, str | None], None]
