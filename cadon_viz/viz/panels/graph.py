"""Similarity graph panel: one clickable sphere per sequence, edges coloured by weight,
nodes coloured by ground-truth category, instance or discovered class. Clicking a
node shows that sequence's frames."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from cadon_viz.viz.colours import colormap_lut, label_colours
from cadon_viz.viz.layouts import edge_list, force_layout
from cadon_viz.viz.panels.base import Panel
from cadon_viz.viz.panels.scenes import thumbnail

if TYPE_CHECKING:
    import viser

    from cadon_viz.viz.context import AppContext

SIZE = 2.0  # layout extent, metres
N_THUMBS = 4


def node_labels(graph, ctx: AppContext, by: str) -> list[str]:
    """One label per node: ``category`` / ``instance`` (graph, else scene.yaml) or ``class``."""
    names = [str(n) for n in graph.names]
    if by == "class":
        classes = discovered_classes(graph)
        return [f"class {c}" for c in classes] if classes is not None else ["?"] * len(names)
    stored = graph.labels if by == "category" else graph.objects
    out = []
    for i, name in enumerate(names):
        value = stored[i] if stored is not None else None
        if value is None:
            try:
                objects = ctx.dataset.scene(name).meta.objects
            except KeyError:
                objects = ()
            attr = "category" if by == "category" else "object"
            value = next((getattr(o, attr) for o in objects if getattr(o, attr)), None)
        out.append(str(value) if value is not None else "unknown")
    return out


def discovered_classes(graph) -> np.ndarray | None:
    """Class per node from the graph stage's class discovery (Louvain on W), if available."""
    try:
        from cadon_viz.graph.classes import discover_classes
    except ImportError:
        return None
    return np.asarray(discover_classes(np.asarray(graph.W), np.asarray(graph.W_minus)).labels)


def default_edges(graph) -> str:
    """``"W"`` when the graph's W has any weight, else ``"similarity"`` (1 - confidence)."""
    if graph is None:
        return "W"
    W = np.array(graph.W, dtype=np.float64)
    np.fill_diagonal(W, 0.0)
    return "W" if (W > 0).any() else "similarity"


def diagnostics_markdown(graph) -> str:
    """The graph's stored diagnostics as a small table ('' when it has none)."""
    from cadon_viz.graph.diagnostics import markdown_rows

    figures = getattr(graph, "diagnostics", None) if graph is not None else None
    if not figures:
        return ""
    rows = markdown_rows(figures)
    head = (f"**Graph diagnostics** ({figures.get('edges', '?')} edges of "
            f"{figures.get('pairs', '?')} pairs; ground truth used to report only)")
    return "\n".join([head, "", "| figure | value |", "|---|---|", *rows]) if rows else head


class GraphPanel(Panel):
    """The similarity graph panel of one client.

    Args:
        on_open_scene: Called with a node's scene name by the "Open in Scenes" button.
    """

    def __init__(self, ctx: AppContext, client: viser.ClientHandle,
                 on_open_scene: Callable[[str], None] | None = None):
        super().__init__(ctx, client, "graph", "Similarity graph")
        self.on_open_scene = on_open_scene
        self.selected: str | None = None
        self._layouts: dict[tuple[int, str], np.ndarray] = {}
        self._nodes = None
        with self.folder:
            self.dims = client.gui.add_dropdown("Layout", ("2D", "3D"))
            self.colour_by = client.gui.add_dropdown("Colour by",
                                                     ("category", "instance", "class"))
            self.edge_kind = client.gui.add_dropdown(
                "Edge weight", ("W", "W_plus", "similarity"),
                initial_value=default_edges(ctx.graph),
                hint="W = max(lam W+ - W-, 0) (the default once W has weight); similarity = "
                     "1 - confidence (low W-)")
            self.min_weight = client.gui.add_slider("Min edge weight (of max)", 0.0, 1.0, 0.01,
                                                    0.05)
            self.status = client.gui.add_markdown("")
            self.figures = client.gui.add_markdown(diagnostics_markdown(ctx.graph))
            self.open_button = client.gui.add_button("Open in Scenes panel", disabled=True)
            self.thumbs = [client.gui.add_image(np.zeros((4, 4, 3), np.uint8), visible=False)
                           for _ in range(N_THUMBS)]
        self.open_button.on_click(lambda _: self._open())
        for control in (self.dims, self.colour_by, self.edge_kind, self.min_weight):
            control.on_update(lambda _: self.draw())
        if ctx.graph is None:
            self.status.content = ("**No similarity graph.** Pass `--graph FILE.npz` (from "
                                   "`cadon-viz graph`) or a run folder holding `graph.npz`.")
        else:
            self.draw()

    def weights(self) -> np.ndarray:
        """The edge weights chosen in the GUI, zero diagonal."""
        graph = self.ctx.graph
        kind = str(self.edge_kind.value)
        if kind == "similarity" and getattr(graph, "confidence", None) is not None:
            W = 1.0 - np.asarray(graph.confidence, np.float64)
        else:
            W = np.asarray(getattr(graph, kind, None) if kind != "similarity" else graph.W,
                           np.float64)
        W = np.array(W, copy=True)
        np.fill_diagonal(W, 0.0)
        return W

    def positions(self) -> np.ndarray:
        dim = 3 if self.dims.value == "3D" else 2
        key = (dim, str(self.edge_kind.value))
        if key not in self._layouts:
            pos = force_layout(self.weights(), dim) * SIZE
            if dim == 2:  # stand the 2D layout on the wall facing the camera
                pos = np.c_[pos[:, 0], np.zeros(len(pos)), pos[:, 1]]
            self._layouts[key] = pos
        return self._layouts[key]

    def draw(self) -> None:
        """Nodes, edges and the colour legend."""
        graph = self.ctx.graph
        if graph is None:
            return
        names = [str(n) for n in graph.names]
        pos = self.positions()
        labels = node_labels(graph, self.ctx, str(self.colour_by.value))
        colours, legend = label_colours(labels)
        if self._nodes is not None:
            self._nodes.remove()
        self._nodes = self.client.scene.add_frame(self.node("nodes"), show_axes=False)
        radius = 0.4 * SIZE / max(4.0, np.sqrt(len(names)) * 3)
        for i, name in enumerate(names):
            handle = self.client.scene.add_icosphere(
                self.node(f"nodes/{i}"), radius=radius, color=tuple(int(c) for c in colours[i]),
                subdivisions=2, position=tuple(pos[i]))
            handle.on_click(lambda _, n=name: self.select(n))
            if len(names) <= 40:
                self.client.scene.add_label(self.node(f"nodes/{i}/label"), name,
                                            position=(0.0, 0.0, radius * 1.3),
                                            font_screen_scale=0.7)
        W = self.weights()
        wmax = float(W.max()) if W.size else 0.0
        edges = edge_list(W, threshold=float(self.min_weight.value) * wmax)
        if len(edges) and wmax > 0:
            segs = np.stack([pos[edges[:, 0]], pos[edges[:, 1]]], axis=1)
            lut = colormap_lut("viridis", 256)
            w = W[edges[:, 0], edges[:, 1]] / wmax
            cols = lut[np.clip((w * 255).astype(int), 0, 255)]
            self.client.scene.add_line_segments(
                self.node("edges"), segs.astype(np.float32),
                np.repeat(cols[:, None, :], 2, axis=1), thickness=2.0, thickness_units="screen")
        else:
            self.client.scene.add_frame(self.node("edges"), show_axes=False)
        palette, _ = label_colours(legend)
        items = " ".join(f"<span style='color:rgb({c[0]},{c[1]},{c[2]})'>&#9679;</span> {n}"
                         for n, c in zip(legend, palette, strict=True))
        self.status.content = (f"{len(names)} sequences, {len(edges)} edges "
                               f"(yellow = heavy). {items}\n\nClick a node to see its frames.")

    def select(self, name: str) -> None:
        """Shows the frames of sequence ``name`` (a click on its node)."""
        self.selected = name
        try:
            scene = self.ctx.dataset.scene(name)
        except KeyError:
            self.status.content = f"Sequence `{name}` is not in this dataset."
            return
        idx = scene.indices
        picks = np.unique(np.linspace(0, len(idx) - 1, min(N_THUMBS, len(idx))).round())
        for thumb in self.thumbs:
            thumb.visible = False
        for thumb, k in zip(self.thumbs, picks, strict=False):
            rec = self.ctx.frames.get((name, idx[int(k)]))
            thumb.image = thumbnail(rec.rgb, 240)
            thumb.label = rec.label
            thumb.visible = True
        self.open_button.disabled = False
        self.open_button.label = f"Open {name} in Scenes panel"

    def _open(self) -> None:
        if self.selected is not None and self.on_open_scene is not None:
            self.on_open_scene(self.selected)

    def on_show(self) -> None:
        if self.dims.value == "3D":
            self.look(np.array([SIZE * 1.2, -SIZE * 1.4, SIZE * 0.9]), np.zeros(3))
        else:
            self.look(np.array([0.0, -SIZE * 1.6, 0.0]), np.zeros(3))
