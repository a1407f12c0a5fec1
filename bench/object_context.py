"""What the object context search (:mod:`cadon_viz.model.context`) costs a click, side by side
with the plain best match, on cached random descriptor images (D = 16, one thread).

Measures, per image size:
    plain_ms: the plain best match of one query (:func:`cadon_viz.model.query.best_match`).
    context_ms: the object context match of one query, its context image already made
        (a click after the first on a source: a distance image, a weighted sum, an argmin).
    setup_ms: the context image of one target for one source (likeness to 512 object
        descriptors, then the window mean): made once per (source, target, model).
    ratio: context_ms / plain_ms.

Usage:
    .venv/bin/python bench/object_context.py [--repeats 30]

The last stdout line is one JSON object.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass

import numpy as np
import tyro


@dataclass(frozen=True)
class ObjectContextBenchConfig:
    """Options of the object context benchmark."""

    repeats: int = 30
    """Timed queries per size (the median is reported)."""
    dim: int = 16
    """Descriptor dimension."""


def _median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000.0 * float(np.median(times))


def time_size(height: int, width: int, dim: int, repeats: int, seed: int = 0) -> dict:
    """The measurements of one image size (see the module docstring)."""
    import torch

    from cadon_viz.model.context import (
        ObjectContext,
        context_image,
        context_match,
        likeness_image,
        object_descriptors,
    )
    from cadon_viz.model.query import best_match, squared_distance_image

    settings, g = ObjectContext(), torch.Generator().manual_seed(seed)
    source = torch.randn(dim, height, width, generator=g)
    target = torch.randn(dim, height, width, generator=g)
    objects = object_descriptors(source, np.ones((height, width), bool), settings.samples)
    radius = settings.radius_px(height, width)
    query = source[:, height // 2, width // 2].clone()

    def setup():
        return context_image(likeness_image(target, objects), radius)

    context = setup()
    plain = _median_ms(lambda: best_match(query, target), repeats)
    searched = _median_ms(lambda: context_match(
        squared_distance_image(query, target).numpy(), context, settings.weight), repeats)
    made = _median_ms(setup, max(3, repeats // 5))
    return {"plain_ms": round(plain, 2), "context_ms": round(searched, 2),
            "setup_ms": round(made, 1), "ratio": round(searched / plain, 2)}


def main() -> None:
    args = tyro.cli(ObjectContextBenchConfig, description=__doc__.splitlines()[0])
    import torch

    torch.set_num_threads(1)
    torch.set_grad_enabled(False)
    result = {}
    for height, width in ((240, 320), (480, 640)):
        size, r = f"{width}x{height}", time_size(height, width, args.dim, args.repeats)
        result[size] = r
        print(f"{size}: plain {r['plain_ms']:.2f} ms, context {r['context_ms']:.2f} ms "
              f"({r['ratio']:.2f}x), context image {r['setup_ms']:.0f} ms once per "
              f"(source, target, model)", flush=True)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
