"""Match pictures as HTML: the target as a CSS background sent once per selection, the
heatmap and the crosshair layered over it by the browser."""

from __future__ import annotations

import numpy as np


def jpeg_base64(image: np.ndarray, quality: int = 80) -> str:
    """An RGB ``uint8`` image as base64 JPEG text (for a data URL)."""
    import base64

    import cv2

    ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2BGR),
                            [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError("could not encode the picture as JPEG")
    return base64.b64encode(jpeg.tobytes()).decode("ascii")


def picture_style(css_class: str, base_jpeg: str) -> str:
    """A ``<style>`` that gives elements of ``css_class`` the target picture as their
    background: sent once per selection, so that a click's HTML need not carry it."""
    return (f"<style>.{css_class}{{background-image:url(data:image/jpeg;base64,{base_jpeg});"
            "background-size:100% 100%}</style>")


def picture_html(caption: str, css_class: str, size: tuple[int, int],
                 heat_jpeg: str | None = None, alpha: float = 0.6,
                 marker: tuple[int, int] | None = None,
                 colour: tuple[int, int, int] = (0, 255, 0)) -> str:
    """One match picture as an HTML ``<figure>``: the target, optionally the heatmap
    stretched over it at opacity ``alpha`` and a crosshair at ``marker``.

    The browser does the blending and the scaling. The target comes from a
    :func:`picture_style` class sent once per selection, so a click sends and encodes
    only the small heatmap. New HTML also shows in a single update, where viser's GUI
    image needs a second render to make its blob URL: one software-rendered frame less
    per click.

    Args:
        caption: Text above the picture (escaped); also the figure's ``data-caption``.
        css_class: The :func:`picture_style` class of the target.
        size: ``(width, height)`` of the target in pixels.
        heat_jpeg: :func:`jpeg_base64` of the heatmap colours, any resolution.
        alpha: Heatmap opacity (the same blend as :func:`blend`).
        marker: Pixel ``(u, v)`` of the match.
        colour: Crosshair colour.
    """
    import html

    w, h = size
    text = html.escape(caption)
    fill = "position:absolute;left:0;top:0;width:100%;height:100%"
    layers = []
    if heat_jpeg is not None:
        layers.append(f'<img data-match="heat" alt="" style="{fill};opacity:{alpha:.3f}" '
                      f'src="data:image/jpeg;base64,{heat_jpeg}">')
    if marker is not None:
        u, v = marker[0] + 0.5, marker[1] + 0.5  # pixel centres
        r = max(7, w // 40) / 2
        stroke = "rgb({},{},{})".format(*colour)
        layers.append(
            f'<svg viewBox="0 0 {w} {h}" preserveAspectRatio="none" style="{fill}">'
            f'<g stroke="{stroke}" stroke-width="2"><line x1="{u - r:.1f}" y1="{v:.1f}" '
            f'x2="{u + r:.1f}" y2="{v:.1f}"/><line x1="{u:.1f}" y1="{v - r:.1f}" '
            f'x2="{u:.1f}" y2="{v + r:.1f}"/></g></svg>')
    return (f'<figure data-caption="{text}" style="margin:0 0 0.5em 0">'
            f'<figcaption style="font-size:0.85em">{text}</figcaption>'
            f'<div class="{css_class}" role="img" aria-label="{text}" '
            f'style="position:relative;width:100%;aspect-ratio:{w}/{h}">{"".join(layers)}'
            '</div></figure>')
