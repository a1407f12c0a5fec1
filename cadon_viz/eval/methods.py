"""The methods an evaluation command compares: models by their table names (each again per
clutter scale and with the object context search), DAISY, and the ``--reference`` among
them."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cadon_viz.model.context_settings import ObjectContext

CONTEXT_SUFFIX = "+context"
"""Added to a method's name for the same descriptors searched with the object context."""


@dataclass(frozen=True)
class WithContext:
    """A describer whose matches are searched with the object context
    (:mod:`cadon_viz.model.context`); its descriptors are ``describer``'s.

    Attributes:
        describer: The method's describer (``describe``, and ``describe_clutter`` if any).
        context: The search's settings.
    """

    describer: Any
    context: ObjectContext

    def describe(self, images):
        return self.describer.describe(images)

    def __getattr__(self, name: str):  # describe_clutter where the describer has one
        if name == "describe_clutter":
            return self.describer.describe_clutter
        raise AttributeError(name)


@dataclass(frozen=True)
class SearchOptions:
    """Query-time settings under which ``eval correspondence`` and ``eval landing`` evaluate
    every model again (the plain model stays the figure; each is paired with it).

    Attributes:
        clutter_scales: Evaluate each model again with its clutter (multi-object) frames
            described at each of these multiples of its training size, as ``NAME@clutterK``
            (objects in clutter look about half as large as in the single-object captures:
            ``scripts/object_scale.py``). Each is paired with its plain model
            (``NAME@clutterK - NAME``).
        object_context: Evaluate every model (and scale) again as ``NAME+context``, its
            matches in clutter frames searched with the object context at this weight
            (:mod:`cadon_viz.model.context`: the clicked object's pixels from the query
            frame's depth, no labels; single-object targets keep the plain best match);
            0: not. Each is paired with its plain search.
        context_radius: Half-width of the object context's window, as a fraction of the
            image diagonal.
    """

    clutter_scales: tuple[float, ...] = ()
    object_context: float = 0.0
    context_radius: float = ObjectContext().radius

    def context(self) -> ObjectContext | None:
        """The object context's settings (None when ``object_context`` is 0).

        Raises:
            OptionError: naming the option that is out of range.
        """
        from cadon_viz.errors import OptionError

        weight, radius = self.object_context, self.context_radius
        if not (math.isfinite(weight) and weight >= 0):
            raise OptionError("--object-context", f"must be a number >= 0 (0: off), got {weight}")
        if not (math.isfinite(radius) and 0 < radius <= 0.5):
            raise OptionError("--context-radius", f"must lie in (0, 0.5] of the image diagonal, "
                                                  f"got {radius}")
        return ObjectContext(weight=weight, radius=radius) if weight > 0 else None


def load_methods(models: tuple[Path, ...], daisy: bool,
                 clutter_scales: tuple[float, ...] = (),
                 context: ObjectContext | None = None) -> dict:
    """The models to evaluate by their table names, each model again as ``NAME@clutterK``
    for every factor ``K`` of ``clutter_scales`` (its clutter frames described at ``K``
    times its training size), and every one of those again as ``NAME+context`` with the
    object context search when ``context`` is given; DAISY last if asked for."""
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
    if context is not None:
        methods |= {f"{name}{CONTEXT_SUFFIX}": WithContext(method, context)
                    for name, method in list(methods.items())}
    if daisy:
        methods["DAISY"] = Daisy()
    return methods


def methods_under(models: tuple[Path, ...], daisy: bool, search: SearchOptions) -> dict:
    """:func:`load_methods` with an evaluation command's query-time settings."""
    return load_methods(models, daisy, search.clutter_scales, search.context())


def clutter_variants(names) -> list[tuple[str, str]]:
    """``(NAME@clutterK, NAME)`` for each method that :func:`load_methods` added for a clutter
    scale, and ``(NAME+context, NAME)`` for each it added for the object context: the pairs
    whose paired difference says what the setting does."""
    pairs = [(name, name.removesuffix(CONTEXT_SUFFIX)) for name in names
             if name.endswith(CONTEXT_SUFFIX)]
    return pairs + [(name, name.rsplit("@clutter", 1)[0]) for name in names
                    if "@clutter" in name and not name.endswith(CONTEXT_SUFFIX)]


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
