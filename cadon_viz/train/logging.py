"""Training logs to Rerun: losses as scalars, descriptor images (PCA to RGB when
D > 3) and a few sampled matches drawn across the image pair.

Only the main process logs. With neither a file nor a live viewer nothing is
recorded and the calls cost nothing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from cadon_viz.model.descriptor_rgb import descriptors_to_rgb
from cadon_viz.model.loss import PairTerm


def _to_uint8(image: torch.Tensor) -> np.ndarray:
    return (image.detach().float().clamp(0, 1) * 255).round().byte().permute(1, 2, 0).cpu().numpy()


class TrainLogger:
    """Logs to a Rerun recording (``.rrd`` file, live viewer, or both).

    Args:
        path: ``.rrd`` file to write, or None.
        live: Spawn (or connect to) a Rerun viewer.
        max_matches: Matches drawn per logged pair.
    """

    def __init__(self, path: Path | None = None, live: bool = False, max_matches: int = 30):
        self.enabled = path is not None or live
        self.max_matches = max_matches
        self.rec = None
        if not self.enabled:
            return
        import rerun as rr

        self.rr = rr
        self.rec = rr.RecordingStream("cadon-viz-train")
        if live:
            self.rec.spawn()
        if path is not None:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            self.rec.save(str(path))

    def scalars(self, step: int, values: dict[str, float]) -> None:
        """``loss/<name>`` scalars at ``step``."""
        if not self.enabled:
            return
        self.rec.set_time("step", sequence=step)
        for name, value in values.items():
            self.rec.log(f"loss/{name}", self.rr.Scalars(float(value)))

    def images(
        self, step: int, images: torch.Tensor, descriptors: torch.Tensor, matches: PairTerm
    ) -> None:
        """The first pair's images, descriptors and matches (images ``[A_0.., B_0..]``)."""
        if not self.enabled:
            return
        rr = self.rr
        self.rec.set_time("step", sequence=step)
        first = (matches.index_a == 0).nonzero().flatten()[: self.max_matches]
        # B of the first pair: where its matches point (variants may stack more than A, B)
        half = int(matches.index_b[first[0]]) if len(first) else images.shape[0] // 2
        a, b = _to_uint8(images[0]), _to_uint8(images[half])
        width = a.shape[1]
        self.rec.log("pair/images", rr.Image(np.concatenate([a, b], axis=1)))
        desc = np.concatenate(
            [descriptors_to_rgb(descriptors[0]), descriptors_to_rgb(descriptors[half])], axis=1
        )
        self.rec.log("pair/descriptors", rr.Image(desc))
        if len(first):
            uv_a = matches.uv_a[first].detach().cpu().numpy()
            uv_b = matches.uv_b[first].detach().cpu().numpy() + np.array([width, 0.0])
            strips = np.stack([uv_a, uv_b], axis=1)
            self.rec.log("pair/images/matches", rr.LineStrips2D(strips, radii=0.5))

    def graph(self, graph, min_weight: float = 0.0) -> None:
        """The similarity graph: nodes labelled by category, edges where ``W > min_weight``."""
        if not self.enabled or graph is None:
            return
        rr = self.rr
        names = [str(n) for n in graph.names]
        labels = [f"{n} ({c})" if c else n for n, c in
                  zip(names, graph.labels or [None] * len(names), strict=True)]
        self.rec.log("graph", rr.GraphNodes(names, labels=labels), static=True)
        rows, cols = np.nonzero(np.triu(np.asarray(graph.W), 1) > min_weight)
        self.rec.log("graph", rr.GraphEdges([(names[a], names[b]) for a, b in
                                             zip(rows, cols, strict=True)],
                                            graph_type="undirected"), static=True)

    def close(self) -> None:
        if self.rec is not None:
            self.rec.flush()
            self.rec.disconnect()
            self.rec = None
