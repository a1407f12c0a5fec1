"""Correspondence panel: click a pixel of the source image, see its best match in
every target image for every model side by side (marker, distance heatmap and the
grasp point in the target's reconstruction), as a distance heatmap, the plain
picture or each model's descriptor colours (:mod:`.match_views`).

The images hang on a wall in the plane ``y = 0`` (see :func:`~cadon_viz.viz.image_plane.wall_pose`):
the source top left, one row per target and one column per model, the
target's reconstruction at the end of its row. A click on the source image
arrives as a ray; :func:`~cadon_viz.viz.image_plane.ray_to_pixel` turns it into the exact pixel.
The click path reads only in-memory caches.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING

import numpy as np

from cadon_viz.model.query import descriptor_at
from cadon_viz.viz.cache import FrameKey, frame_label
from cadon_viz.viz.html_pictures import jpeg_base64, picture_html, picture_style
from cadon_viz.viz.image_plane import ImagePlane, ray_to_pixel, uv_to_world, wall_pose
from cadon_viz.viz.layouts import grid_centres
from cadon_viz.viz.matching import MatchResult, match_one
from cadon_viz.viz.panels.base import Panel
from cadon_viz.viz.panels.match_views import (
    VIEW_LABELS,
    VIEWS,
    DescriptorRows,
    MatchPicture,
    marker_colour,
    marker_colour_name,
)
from cadon_viz.viz.panels.match_wall import (
    ThumbnailPlacement,
    add_thumbnail,
    grasp_position,
    pose_kwargs,
)

if TYPE_CHECKING:
    import viser

    from cadon_viz.viz.context import AppContext

CELL = 1.0  # image width on the wall, metres
GAP = 0.12
JPEG_QUALITY = 80
# The reconstruction beside a target row is a thumbnail; more triangles only slow
# every frame of a software-rendered browser.
MESH_TRIANGLES = 3_000
NONE = "(none)"
_POOL = ThreadPoolExecutor(2, thread_name_prefix="cadon-viz-match")  # shared by all clients


class MatchPanel(Panel):
    """The correspondence panel of one client."""

    def __init__(self, ctx: AppContext, client: viser.ClientHandle):
        super().__init__(ctx, client, "match", "Correspondence")
        keys = ctx.frame_keys()
        self._by_label = {frame_label(k): k for k in keys}
        labels = list(self._by_label)
        with self.folder:
            self.source_dropdown = client.gui.add_dropdown("Source", labels)
            self.target_dropdown = client.gui.add_dropdown("Target", labels)
            add = client.gui.add_button("Add target")
            clear = client.gui.add_button("Clear targets")
            self.view_dropdown = client.gui.add_dropdown(
                "View", [VIEW_LABELS[v] for v in VIEWS], initial_value=VIEW_LABELS[VIEWS[0]])
            self.masked_checkbox = client.gui.add_checkbox("Objects only", False)
            self.above_table_checkbox = client.gui.add_checkbox(
                "Search above the table", False,
                hint="Match only pixels standing above the table plane found in the "
                     "target's depth (no labels): clicks stay off the background.")
            self.context_checkbox = client.gui.add_checkbox(
                "Object context in clutter", False,
                hint="In clutter targets, prefer matches whose neighbourhood looks like the "
                     "source's object (seen above its table, no labels).")
            self.targets_md = client.gui.add_markdown("")
            self.result_md = client.gui.add_markdown("Click a pixel of the source image.")
            self._pictures_folder = client.gui.add_folder("Match pictures")
        self.source: FrameKey = keys[0]
        self.targets: list[FrameKey] = [self._default_target(keys)]
        self.source_plane: ImagePlane | None = None
        self.last_results: list[MatchResult] = []
        self.last_pixel: tuple[int, int] | None = None
        self.clicks = 0
        self.latencies_ms: deque[float] = deque(maxlen=10_000)
        self._wall = None
        self._busy = threading.RLock()
        self._cells: dict[tuple[int, str], tuple[viser.ImageHandle, ImagePlane]] = {}
        self._pictures: dict[tuple[int, str], MatchPicture] = {}
        self._styles: list[viser.GuiHtmlHandle] = []
        self._rebuilds = 0
        self._markers: dict[tuple[int, str], viser.SceneNodeHandle] = {}
        self._grasp: dict[tuple[int, str], viser.SceneNodeHandle] = {}
        self._thumbnails: dict[int, ThumbnailPlacement] = {}  # by target index
        self.view = VIEWS[0]
        self._rows: DescriptorRows | None = None
        self._shown_view: tuple[str, bool] | None = None
        self._last_shown: list[tuple[int, MatchResult]] = []
        by_view_label = {label: v for v, label in VIEW_LABELS.items()}
        self.view_dropdown.on_update(lambda _: self.set_view(
            by_view_label[self.view_dropdown.value]))
        self.masked_checkbox.on_update(lambda _: self.set_view(self.view))
        for option in (self.above_table_checkbox, self.context_checkbox):
            option.on_update(lambda _: self.last_pixel is not None and self.click(self.last_pixel))
        self.source_dropdown.value = frame_label(self.source)
        self.target_dropdown.value = frame_label(self.targets[0])
        self.source_dropdown.on_update(lambda _: self.set_source(self._key(
            self.source_dropdown.value)))
        add.on_click(lambda _: self.add_target(self._key(self.target_dropdown.value)))
        clear.on_click(lambda _: self.set_targets([]))
        self._rebuild()

    # ----------------------------------------------------------------- selection

    def _key(self, label: str) -> FrameKey:
        return self._by_label[label]

    @staticmethod
    def _default_target(keys: list[FrameKey]) -> FrameKey:
        others = [k for k in keys if k[0] != keys[0][0]]
        if others:
            return others[0]
        return keys[min(len(keys) - 1, max(1, len(keys) // 4))]

    def set_source(self, key: FrameKey) -> None:
        with self._busy:
            if key != self.source:
                self.source = key
                self.source_dropdown.value = frame_label(key)  # fires a no-op set_source
                self._rebuild()

    def add_target(self, key: FrameKey) -> None:
        with self._busy:
            if key not in self.targets:
                self.set_targets([*self.targets, key])

    def set_targets(self, keys: list[FrameKey]) -> None:
        with self._busy:
            self.targets = list(dict.fromkeys(keys))
            self._rebuild()

    def _rebuild(self) -> None:
        """Loads and describes the selection (network runs here, never on click), then
        lays out the wall."""
        with self._busy:  # viser may run a click and a selection change at once
            self._rebuild_locked()

    def _rebuild_locked(self) -> None:
        ctx = self.ctx
        self.result_md.content = "Computing descriptors..."
        ctx.descriptors.warm([self.source, *self.targets])
        self.last_results, self.last_pixel = [], None
        if self._wall is not None:
            self._wall.remove()  # and every node under it
        self._wall = self.client.scene.add_frame(self.node("wall"), show_axes=False)
        for picture in self._pictures.values():
            picture.handle.remove()
        for style in self._styles:
            style.remove()
        self._styles = []
        if self._rows is not None:
            self._rows.remove()
        self._rows, self._last_shown = None, []
        self._rebuilds += 1
        self._cells, self._markers, self._grasp, self._thumbnails = {}, {}, {}, {}
        self._pictures = {}
        models = ctx.models
        src = ctx.frames.get(self.source)
        h, w = src.rgb.shape[:2]
        cell_h = CELL * h / w
        centres = grid_centres(1 + len(self.targets), 3, CELL, cell_h, GAP)
        x, z = centres[0, 0]
        self.source_plane = ImagePlane(w, h, CELL, wall_pose(x, z))
        image = self.client.scene.add_image(
            self.node("wall/source"), src.rgb, CELL, cell_h, format="jpeg",
            jpeg_quality=JPEG_QUALITY, **pose_kwargs(self.source_plane.T_world_plane),
        )
        image.on_click(self._on_source_click)
        self._label("wall/source_label", f"source (click it):\n{src.label}", centres[0, 0], cell_h)
        self._source_marker = self._marker("wall/source_marker", (255, 255, 0), visible=False)
        legend = "\n".join(f"{m.name}: {marker_colour_name(j)} marker"
                           for j, m in enumerate(models))
        self._label("wall/legend", f"best matches\n{legend}", centres[0, 1], cell_h)
        for i, key in enumerate(self.targets):
            rec = ctx.frames.get(key)
            th, tw = rec.rgb.shape[:2]
            row = 1 + i
            self._label(f"wall/t{i}_label", f"target {i + 1}:\n{rec.label}", centres[row, 0],
                        cell_h, anchor="top-left", offset=(0.0, -cell_h / 2))
            # One picture of the target on the wall with every model's marker on it; the
            # heatmaps go to the control panel (see _show for why).
            x, z = centres[row, 1]
            plane = ImagePlane(tw, th, CELL, wall_pose(x, z))
            handle = self.client.scene.add_image(
                self.node(f"wall/t{i}/image"), rec.rgb, CELL, CELL * th / tw,
                format="jpeg", jpeg_quality=JPEG_QUALITY, **pose_kwargs(plane.T_world_plane),
            )
            # the target picture goes to the browser once, as a CSS class every click uses
            css_class = f"cadon-match-{id(self):x}-{self._rebuilds}-t{i}"
            with self._pictures_folder:
                self._styles.append(self.client.gui.add_html(
                    picture_style(css_class, jpeg_base64(rec.rgb, JPEG_QUALITY))))
            for j, m in enumerate(models):
                self._cells[(i, m.name)] = (handle, plane)
                caption = f"target {i + 1}, {m.name}"
                with self._pictures_folder:
                    picture = self.client.gui.add_html(
                        picture_html(caption, css_class, (tw, th)))
                self._pictures[(i, m.name)] = MatchPicture(picture, caption, css_class, (tw, th))
                self._markers[(i, m.name)] = self._marker(f"wall/t{i}/{m.name}_marker",
                                                          marker_colour(j), visible=False)
            self._add_reconstruction(i, key, centres[row, 2], cell_h)
        self.targets_md.content = "Targets: " + (
            ", ".join(f"`{frame_label(k)}`" for k in self.targets) or NONE)
        self._apply_view()
        self.result_md.content = "Click a pixel of the source image."
        if self.root.visible:
            self.on_show()

    # ----------------------------------------------------------------- views

    def set_view(self, view: str, masked: bool | None = None) -> None:
        """Shows the match pictures as ``heatmap``, ``picture`` or ``descriptors``
        (descriptor colours, object-masked when ``masked``); redraws the last click."""
        if view not in VIEWS:
            raise ValueError(f"unknown view {view!r}; choose one of {VIEWS}")
        with self._busy:
            self.view = view
            if self.view_dropdown.value != VIEW_LABELS[view]:
                self.view_dropdown.value = VIEW_LABELS[view]  # fires a no-op set_view
            if masked is not None and bool(self.masked_checkbox.value) != masked:
                self.masked_checkbox.value = masked
            if self._shown_view != (view, bool(self.masked_checkbox.value)):
                self._apply_view()  # (the widgets' own callbacks come back here: no-ops)

    def _apply_view(self) -> None:
        """Shows the current view's pictures, with the last click if there was one."""
        self._shown_view = (self.view, bool(self.masked_checkbox.value))
        descriptors = self.view == "descriptors"
        if descriptors and self._rows is None:
            self.result_md.content = "Colouring descriptors..."
            with self._pictures_folder:
                self._rows = DescriptorRows(self.ctx, self.client, f"cadon-desc-{id(self):x}-"
                                            f"{self._rebuilds}", [self.source, *self.targets],
                                            [marker_colour(j) for j in range(len(self.ctx.models))])
            self.result_md.content = "Click a pixel of the source image."
        with self.client.atomic():
            if self._rows is not None:
                self._rows.set_visible(descriptors)
                if descriptors:
                    self._rows.show(self.last_pixel, self._last_shown,
                                    bool(self.masked_checkbox.value))
            for picture in self._pictures.values():
                picture.handle.visible = not descriptors
            if not descriptors:
                for i, res in self._last_shown:
                    pic = self._pictures.get((i, res.model))
                    if pic is not None:
                        pic.handle.content = pic.html(res, self.view == "heatmap")
        self.client.flush()

    def _label(self, name, text, centre, cell_h, anchor="bottom-left", offset=(0.0, 0.02)):
        x = centre[0] - CELL / 2 + offset[0]
        z = centre[1] + cell_h / 2 + offset[1]
        self.client.scene.add_label(self.node(name), text, position=(x, -0.01, z),
                                    anchor=anchor, font_screen_scale=0.9)

    def _marker(self, name: str, colour, visible: bool = True):
        return self.client.scene.add_icosphere(self.node(name), radius=0.012, color=colour,
                                               subdivisions=2, visible=visible)

    def _add_reconstruction(self, i: int, key: FrameKey, centre, cell_h: float) -> None:
        mesh = self.ctx.mesh(key[0], MESH_TRIANGLES)
        if mesh is None:
            self._label(f"wall/t{i}_nomesh", "no mesh:\ncadon-viz reconstruct", centre, cell_h,
                        anchor="top-left", offset=(0.05, -0.1))
            return
        self._thumbnails[i] = add_thumbnail(self.client, self.node(f"wall/t{i}/mesh"), mesh,
                                              centre, min(CELL, cell_h))
        for j, m in enumerate(self.ctx.models):
            self._grasp[(i, m.name)] = self.client.scene.add_icosphere(
                self.node(f"wall/t{i}/grasp_{m.name}"), radius=0.02, color=marker_colour(j),
                visible=False)

    # ----------------------------------------------------------------- clicks

    def _on_source_click(self, event) -> None:
        t0 = time.perf_counter()
        if self.source_plane is None:
            return
        pixel = ray_to_pixel(self.source_plane, np.asarray(event.ray_origin),
                             np.asarray(event.ray_direction))
        if pixel is not None:
            self.click(pixel, t0)

    def click(self, pixel: tuple[int, int], t0: float | None = None) -> list[MatchResult]:
        """Matches source pixel ``(u, v)`` in every target with every model and shows it.

        Reads only in-memory caches; returns the results (also kept in ``last_results``).
        """
        t0 = time.perf_counter() if t0 is None else t0
        with self._busy:
            return self._click_locked(pixel, t0)

    def _click_locked(self, pixel: tuple[int, int], t0: float) -> list[MatchResult]:
        ctx = self.ctx
        queries = []
        for m in ctx.models:
            src_desc = ctx.descriptors.peek(self.source, m.name)
            if src_desc is None:
                self.result_md.content = "Descriptors are not ready yet."
                return []
            queries.append(descriptor_at(src_desc, pixel))
        jobs = []  # target by target, models side by side
        for i, key in enumerate(self.targets):
            for j, (m, query) in enumerate(zip(ctx.models, queries, strict=True)):
                rec, desc = ctx.frames.peek(key), ctx.descriptors.peek(key, m.name)
                if rec is None or desc is None or (i, m.name) not in self._pictures:
                    continue
                index = (ctx.descriptors.peek_above_table_index(key, m.name)
                         if self.above_table_checkbox.value else None)
                jobs.append((i, j, m, query, rec, desc, ctx.descriptors.peek_small(key, m.name),
                             index or ctx.descriptors.peek_index(key, m.name), key))
        use_context = self.context_checkbox.value and ctx.contexts is not None

        def run(job):
            i, j, m, query, rec, desc, small, index, key = job
            context = None
            if use_context and ctx.contexts.is_clutter(key):
                image = ctx.contexts.get(self.source, key, m.name)
                context = None if image is None else (image, ctx.contexts.settings.weight)
            res = match_one(m.name, query, rec, desc, pixel, m.kernel, heat_desc=small,
                            marker_colour=marker_colour(j), index=index, context=context)
            if self.view == "descriptors":
                return res, ""  # the descriptor rows are drawn in _show
            return res, self._pictures[(i, m.name)].html(res, self.view == "heatmap")

        # torch and OpenCV release the GIL: the pairs are matched side by side
        done = list(_POOL.map(run, jobs)) if len(jobs) > 1 else [run(job) for job in jobs]
        results = [res for res, _ in done]
        self.clicks += 1
        self._show(pixel, [(job[0], job[2].name, res, html)
                           for job, (res, html) in zip(jobs, done, strict=True)])
        self.latencies_ms.append((time.perf_counter() - t0) * 1000.0)
        self.last_results, self.last_pixel = results, pixel
        if ctx.rerun is not None:
            ctx.rerun.log_matches(self.source, pixel, self.targets, results)
        return results

    def _show(self, pixel: tuple[int, int],
              shown: list[tuple[int, str, MatchResult, str]]) -> None:
        """Shows ``(target index, model, result, picture html)`` of one click."""
        lines = [f"**Click {self.clicks}**: source pixel `({pixel[0]}, {pixel[1]})`", ""]
        # Two batches. The browser applies a batch that touches only the GUI (the match
        # pictures and the text) as soon as it arrives; one that also moves 3D nodes
        # waits for the next frame of the 3D view, a long wait in a software-rendered
        # browser. So the pictures go first, on their own.
        self._last_shown = [(i, res) for i, _, res, _ in shown]
        with self.client.atomic():
            if self.view == "descriptors" and self._rows is not None:
                self._rows.show(pixel, self._last_shown, bool(self.masked_checkbox.value))
            for i, model, res, html in shown:
                if html:
                    self._pictures[(i, model)].handle.content = html
                p = res.point_world
                where = "no depth" if p is None else "({:.3f}, {:.3f}, {:.3f}) m".format(*p)
                lines.append(f"- t{i + 1} **{model}**: match `({res.uv[0]}, {res.uv[1]})` "
                             f"d={res.distance:.3f}, 3D {where}")
            self.result_md.content = "\n".join(lines)
        self.client.flush()
        with self.client.atomic():
            self._source_marker.position = tuple(uv_to_world(self.source_plane, *pixel, 0.01))
            self._source_marker.visible = True
            for i, model, res, _ in shown:
                _, plane = self._cells[(i, model)]
                marker = self._markers[(i, model)]
                marker.position = tuple(uv_to_world(plane, res.uv[0], res.uv[1], 0.01))
                marker.visible = True
                self._place_grasp(i, model, res.point_world)
        self.client.flush()

    def _place_grasp(self, i: int, model: str, point: np.ndarray | None) -> None:
        grasp = self._grasp.get((i, model))
        if grasp is None:
            return
        position = grasp_position(self._thumbnails[i], point)
        grasp.visible = position is not None  # no depth, or outside the reconstruction
        if position is not None:
            grasp.position = position

    def on_show(self) -> None:
        rows = 1 + len(self.targets)
        cols = 3
        cell_h = CELL * 0.75 if self.source_plane is None else self.source_plane.render_height
        width = cols * (CELL + GAP) - GAP
        height = rows * (cell_h + GAP) + 0.2
        self.face(width / 2 - CELL / 2, -(height / 2) + cell_h / 2 + 0.15, width, height)
