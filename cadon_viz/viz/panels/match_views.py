"""The Match panel's views of a click: heatmap, plain picture, descriptor colours.

``heatmap`` and ``picture`` draw each (target, model) :class:`MatchPicture` of
:mod:`cadon_viz.viz.panels.match` (with and without the distance heatmap), the match
marked in the model's :func:`marker_colour`. The
``descriptors`` view is :class:`DescriptorRows`: one row for the source and one per
target, every model's descriptor colours side by side, the click (source) and each
model's best match (targets) marked. Colour images reach the browser once per
selection as CSS classes, full and object-masked, so a click sends only markers.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from cadon_viz.viz.cache import FrameKey, frame_label
from cadon_viz.viz.descriptor_colours import BACKGROUND_GREY
from cadon_viz.viz.html_pictures import jpeg_base64, picture_html, picture_style

if TYPE_CHECKING:
    import numpy as np
    import viser

    from cadon_viz.viz.context import AppContext
    from cadon_viz.viz.matching import MatchResult

VIEWS = ("heatmap", "descriptors", "picture")
VIEW_LABELS = {"heatmap": "distance heatmap", "descriptors": "descriptor colours",
               "picture": "picture"}
SOURCE_MARKER = (255, 255, 0)
JPEG_QUALITY = 85  # of the descriptor-colour pictures
HEAT_JPEG_QUALITY = 80  # of a click's heatmap, as the target pictures under it
MODEL_COLOURS = ((0, 230, 0), (0, 190, 255), (255, 0, 220), (255, 170, 0), (255, 255, 255))
MODEL_COLOUR_NAMES = ("green", "blue", "magenta", "orange", "white")


def marker_colour(i: int) -> tuple[int, int, int]:
    """The marker colour of the ``i``-th model (the palette repeats after five)."""
    return MODEL_COLOURS[i % len(MODEL_COLOURS)]


def marker_colour_name(i: int) -> str:
    """The name of :func:`marker_colour` ``(i)``, for the wall's legend."""
    return MODEL_COLOUR_NAMES[i % len(MODEL_COLOUR_NAMES)]


@dataclass(frozen=True)
class MatchPicture:
    """One (target, model) match picture in the control panel and what every click reuses.

    Attributes:
        handle: The picture's HTML element.
        caption: Its caption.
        css_class: The :func:`picture_style` class of the target picture.
        size: ``(width, height)`` of the target in pixels.
    """

    handle: viser.GuiHtmlHandle
    caption: str
    css_class: str
    size: tuple[int, int]

    def html(self, res: MatchResult, heatmap: bool) -> str:
        """The picture of one match in the heatmap view (``heatmap``) or the picture view:
        the target, the distance heatmap over it, the match marked in the model's colour."""
        heat = jpeg_base64(res.heat, HEAT_JPEG_QUALITY) if heatmap else None
        return picture_html(self.caption, self.css_class, self.size, heat, res.alpha, res.uv,
                            res.marker_colour)


def masked_colours(colours: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Descriptor colours with everything outside the object mask a dark grey."""
    out = colours.copy()
    out[~mask] = BACKGROUND_GREY
    return out


def cell_class(prefix: str, row: int, model_index: int, masked: bool) -> str:
    """CSS class of one descriptor-colour picture (row 0 is the source)."""
    return f"{prefix}-r{row}-m{model_index}{'-obj' if masked else ''}"


def row_html(title: str, cells: Sequence[tuple[str, str, tuple[int, int],
                                              tuple[int, int] | None, tuple[int, int, int]]],
             row: str) -> str:
    """One row of descriptor-colour pictures side by side.

    Args:
        title: Text above the row (escaped).
        cells: ``(caption, css class, (width, height), marker pixel, marker colour)`` each.
        row: ``data-descriptor-row`` of the row (``source``, ``t1``, ...), for tests.
    """
    inner = "".join(
        f'<div data-descriptor-cell="{html.escape(row)}/{html.escape(caption)}">'
        + picture_html(caption, css, size, None, marker=marker, colour=colour) + "</div>"
        for caption, css, size, marker, colour in cells)
    return (f'<div data-descriptor-row="{html.escape(row)}" style="margin:0 0 0.4em 0">'
            f'<div style="font-size:0.85em;font-weight:600">{html.escape(title)}</div>'
            f'<div style="display:grid;grid-template-columns:repeat({max(1, len(cells))},'
            f'minmax(0,1fr));gap:0.4em">{inner}</div></div>')


class DescriptorRows:
    """The descriptor-colour view of one selection in one client's control panel.

    Args:
        ctx: Shared app state (descriptor colours are computed here if missing).
        client: The browser tab.
        prefix: Unique CSS class prefix for this selection.
        frames: The source, then every target.
        colours: ``(model index) -> model colour`` of the markers.
    """

    def __init__(self, ctx: AppContext, client: viser.ClientHandle, prefix: str,
                 frames: Sequence[FrameKey], colours: Sequence[tuple[int, int, int]]):
        self.ctx = ctx
        self.prefix = prefix
        self.frames = list(frames)
        self.models = [m.name for m in ctx.models]
        self.marker_colours = list(colours)
        self.masked = False
        self.sizes: list[tuple[int, int]] = []
        self._styles: list[viser.GuiHtmlHandle] = []
        css = []
        for r, key in enumerate(self.frames):
            rec = ctx.frames.get(key)
            self.sizes.append((rec.rgb.shape[1], rec.rgb.shape[0]))
            for j, name in enumerate(self.models):
                full = ctx.descriptors.colours(key, name)
                for masked, image in ((False, full), (True, masked_colours(full, rec.mask))):
                    css.append(picture_style(cell_class(prefix, r, j, masked),
                                             jpeg_base64(image, JPEG_QUALITY)))
                if ctx.rerun is not None:
                    ctx.rerun.log_descriptor_colours(key, name, full)
        self._styles.append(client.gui.add_html("".join(css)))
        self.rows = [client.gui.add_html(self.html(r, None, {})) for r in range(len(frames))]

    def title(self, r: int) -> str:
        what = "source (click it on the wall)" if r == 0 else f"target {r}"
        return f"{what}: {frame_label(self.frames[r])}, descriptor colours"

    def html(self, r: int, pixel: tuple[int, int] | None,
             matches: dict[tuple[int, str], tuple[int, int]]) -> str:
        """Row ``r`` (0 = source) with the click at ``pixel`` and ``(target index, model)
        -> match pixel``."""
        cells = []
        for j, name in enumerate(self.models):
            if r == 0:
                marker, colour = pixel, SOURCE_MARKER
            else:
                marker, colour = matches.get((r - 1, name)), self.marker_colours[j]
            cells.append((name, cell_class(self.prefix, r, j, self.masked), self.sizes[r],
                          marker, colour))
        return row_html(self.title(r), cells, "source" if r == 0 else f"t{r}")

    def show(self, pixel: tuple[int, int] | None, results: Sequence[tuple[int, MatchResult]],
             masked: bool) -> None:
        """Draws every row: the click and the ``(target index, result)`` matches."""
        self.masked = masked
        matches = {(i, res.model): res.uv for i, res in results}
        for r, handle in enumerate(self.rows):
            handle.content = self.html(r, pixel, matches)

    def set_visible(self, visible: bool) -> None:
        for handle in self.rows:
            handle.visible = visible

    def remove(self) -> None:
        for handle in [*self._styles, *self.rows]:
            handle.remove()
