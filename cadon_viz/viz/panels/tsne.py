"""TSNE panel: each model's descriptors of on-object pixels embedded in 2D, side by
side on the wall, coloured by category or instance; the selected model also as an
interactive plotly scatter in the control panel."""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cadon_viz.viz.colours import label_colours
from cadon_viz.viz.layouts import normalise_points
from cadon_viz.viz.panels.base import Panel

if TYPE_CHECKING:
    import viser

    from cadon_viz.viz.context import AppContext

SIZE = 1.0  # each embedding's extent on the wall, metres
GAP = 0.3


@dataclass(frozen=True)
class Embedding:
    """A model's TSNE: ``points (N, 2)`` with ``category`` and ``instance`` per point."""

    model: str
    points: np.ndarray
    category: tuple[str, ...]
    instance: tuple[str, ...]


def sample_frames(ctx: AppContext, n_images: int) -> list[tuple[str, int]]:
    """About ``n_images`` frames, evenly spaced within each scene, every scene alike.

    Only single-object sequences (when there are any): a pixel is labelled by its scene's
    object, which a multi-object frame does not have.
    """
    scenes = ctx.dataset.by_kind("single_object") or list(ctx.dataset)
    per_scene = max(1, -(-n_images // max(1, len(scenes))))
    out: list[tuple[str, int]] = []
    for s in scenes:
        idx = s.indices
        picks = np.unique(np.linspace(0, len(idx) - 1, min(per_scene, len(idx))).round())
        out += [(s.name, idx[int(k)]) for k in picks]
    return out


def embed(
    ctx: AppContext, model: str, n_images: int = 24, n_pixels: int = 100, seed: int = 0
) -> Embedding:
    """Samples on-object pixels of ``n_images`` frames and embeds their descriptors with TSNE."""
    from cadon_viz.eval.tsne import embed as tsne_embed

    rng = np.random.default_rng(seed)
    samples, cats, insts = [], [], []
    for key in sample_frames(ctx, n_images):
        rec = ctx.frames.get(key)
        desc = ctx.descriptors.get(key, model).numpy()
        rows, cols = np.nonzero(rec.mask)
        if len(rows) == 0:
            continue
        pick = rng.choice(len(rows), size=min(n_pixels, len(rows)), replace=False)
        samples.append(desc[:, rows[pick], cols[pick]].T)
        objects = ctx.dataset.scene(key[0]).meta.objects
        cat = next((o.category for o in objects if o.category), None) or "unknown"
        inst = next((o.object for o in objects if o.object), None) or key[0]
        cats += [cat] * len(pick)
        insts += [inst] * len(pick)
    if not samples:
        return Embedding(model, np.zeros((0, 2)), (), ())
    pts = tsne_embed(np.concatenate(samples).astype(np.float32), seed)
    return Embedding(model, normalise_points(pts, SIZE), tuple(cats), tuple(insts))


class TsnePanel(Panel):
    """The TSNE panel of one client."""

    def __init__(self, ctx: AppContext, client: viser.ClientHandle):
        super().__init__(ctx, client, "tsne", "TSNE")
        names = [m.name for m in ctx.models]
        with self.folder:
            self.colour_by = client.gui.add_dropdown("Colour by", ("category", "instance"))
            self.model_dropdown = client.gui.add_dropdown("Plot model", names)
            self.status = client.gui.add_markdown("Open this panel to compute the TSNE.")
            self.plot = None
        self._thread: threading.Thread | None = None
        self.colour_by.on_update(lambda _: self.draw())
        self.model_dropdown.on_update(lambda _: self.draw())

    def on_show(self) -> None:
        self.compute(wait=False)
        n = len(self.ctx.models)
        width = n * (SIZE + GAP) - GAP
        self.face(width / 2 - SIZE / 2, 0.05, width, SIZE + 0.3)

    def compute(self, wait: bool = True) -> None:
        """Computes missing embeddings (shared by every client) and draws them."""
        if self._thread is None or not self._thread.is_alive():
            self._thread = threading.Thread(target=self._compute, daemon=True)
            self._thread.start()
        if wait:
            self._thread.join()

    def _compute(self) -> None:
        ctx = self.ctx
        for m in ctx.models:
            with ctx.tsne_lock:
                if m.name in ctx.tsne_results:
                    continue
                self.status.content = f"Computing the TSNE of **{m.name}**..."
                ctx.tsne_results[m.name] = embed(ctx, m.name)
        self.draw()

    def draw(self) -> None:
        """Draws every computed embedding, coloured by the chosen label."""
        with self.ctx.tsne_lock:
            results = dict(self.ctx.tsne_results)
        if not results:
            return
        by = str(self.colour_by.value)
        all_labels = [x for e in results.values() for x in getattr(e, by)]
        _, names = label_colours(all_labels)
        for j, m in enumerate(self.ctx.models):
            e = results.get(m.name)
            if e is None:
                continue
            labels = getattr(e, by)
            colours, _ = _colours_for(labels, names)
            x0 = j * (SIZE + GAP)
            pts = np.c_[e.points[:, 0] + x0, np.full(len(e.points), -0.0), e.points[:, 1]]
            self.client.scene.add_point_cloud(self.node(f"points/{m.name}"), pts.astype(
                np.float32), colours, point_size=0.012, point_shape="circle")
            self.client.scene.add_label(self.node(f"labels/{m.name}"), m.name,
                                        position=(x0 - SIZE / 2, 0.0, SIZE / 2 + 0.08))
        palette, _ = _colours_for(names, names)
        legend = " ".join(
            f"<span style='color:rgb({c[0]},{c[1]},{c[2]})'>&#9679;</span> {n}"
            for n, c in zip(names, palette, strict=True))
        self.status.content = f"{sum(len(e.points) for e in results.values())} points. {legend}"
        self._plot(results.get(str(self.model_dropdown.value)), by, names)

    def _plot(self, e: Embedding | None, by: str, names: list[str]) -> None:
        if e is None:
            return
        import plotly.graph_objects as go

        fig = go.Figure()
        labels = np.asarray(getattr(e, by))
        palette, _ = _colours_for(names, names)
        for name, c in zip(names, palette, strict=True):
            sel = labels == name
            if sel.any():
                fig.add_trace(go.Scattergl(
                    x=e.points[sel, 0], y=e.points[sel, 1], mode="markers", name=name,
                    marker={"size": 4, "color": f"rgb({c[0]},{c[1]},{c[2]})"}))
        fig.update_layout(margin={"l": 0, "r": 0, "t": 24, "b": 0}, title=e.model,
                          showlegend=True)
        if self.plot is None:
            with self.folder:
                self.plot = self.client.gui.add_plotly(fig, aspect=1.0)
        else:
            self.plot.figure = fig


def _colours_for(labels, names: list[str]) -> tuple[np.ndarray, list[str]]:
    """Colours of ``labels`` using the palette order of ``names`` (consistent across models)."""
    palette, _ = label_colours(names)
    table = dict(zip(names, palette, strict=True))
    if not len(labels):
        return np.zeros((0, 3), np.uint8), names
    return np.stack([table[str(x)] for x in labels]).astype(np.uint8), names
