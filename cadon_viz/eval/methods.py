"""The methods an evaluation command compares: models by their table names (each again per
clutter scale), DAISY, and the ``--reference`` among them."""

from __future__ import annotations

import math
from pathlib import Path


def load_methods(models: tuple[Path, ...], daisy: bool,
                 clutter_scales: tuple[float, ...] = ()) -> dict:
    """The models to evaluate by their table names, each model again as ``NAME@clutterK``
    for every factor ``K`` of ``clutter_scales`` (its clutter frames described at ``K``
    times its training size), DAISY last if asked for."""
    from cadon_viz.errors import OptionError
    from cadon_viz.eval.daisy import Daisy
    from cadon_viz.model.checkpoint import model_name
    from cadon_viz.model.infer import DescriptorModel
    from cadon_viz.model.scale import AtScale, ByFrameKind, at_training_size

    for factor in clutter_scales:
        if not (math.isfinite(factor) and factor > 0):
            raise OptionError("--clutter-scales", f"each factor must be a positive number, "
                                                  f"got {factor}")
    methods: dict = {}
    for path in models:  # each described at the size it was trained at (model.scale)
        model = DescriptorModel.load(path)
        name = model_name(path, model.meta)
        methods[name] = at_training_size(model)
        for factor in clutter_scales:
            methods[f"{name}@clutter{factor:g}"] = ByFrameKind(methods[name],
                                                               AtScale(model, factor))
    if daisy:
        methods["DAISY"] = Daisy()
    return methods


def clutter_variants(names) -> list[tuple[str, str]]:
    """``(NAME@clutterK, NAME)`` for each method that :func:`load_methods` added for a clutter
    scale: the pairs whose paired difference says what the scale does."""
    return [(name, name.rsplit("@clutter", 1)[0]) for name in names if "@clutter" in name]


def reference_name(reference: str | None, methods: dict) -> str:
    """The ``--reference`` method: ``don`` by default; a given name must be a method's.

    Raises:
        OptionError: naming the methods when ``reference`` is none of them.
    """
    from cadon_viz.errors import OptionError

    if reference is None:
        return "don"
    if reference not in methods:
        raise OptionError("--reference", f"{reference!r} names no method being evaluated "
                                         f"(they are: {', '.join(methods)})")
    return reference
