"""The parameters of a similarity-graph build and of the walks on it (import-light: the
training configuration nests :class:`GraphConfig`, and ``cadon-viz graph`` reads it from
the command line)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Literal

from cadon_viz.errors import OptionError

WPlusKind = Literal["count", "cooccurrence", "intersection"]
NegativeKind = Literal["confidence", "complement"]
ScaleKind = Literal["rms", "none"]
DiscoverKind = Literal["louvain", "greedy", "hdbscan", "none"]
"""Class discovery without K run on a finished graph (``none`` to skip; see ``classes.py``)."""


class GraphOptionError(OptionError):
    """A :class:`GraphConfig` field out of its range: ``bad graph option: <reason>``.

    A :class:`cadon_viz.errors.UserError` and a ``ValueError``, so the command line prints
    it as one ``ERROR`` line.
    """

    def __init__(self, reason: str):
        super().__init__("bad graph option", reason)

    def __reduce__(self):
        return (type(self), (self.reason,))


@dataclass(frozen=True)
class GraphConfig:
    """Parameters of the graph build.

    Attributes:
        n_local: Local clusters per sequence (N_l).
        n_global: Global clusters over all frames (N_g), capped by the number of frames.
        lam: Weight lambda of W+ in ``W = max(lambda W+ - W-, 0)``.
        w_plus: Definition of W+ (see ``similarity.py``).
        scale: ``"none"`` (default, the paper's W-) uses the features as they are;
            ``"rms"`` measures W- on features scaled by one global factor ``s`` that gives
            them unit mean variance per dimension (``s = 1 / sqrt(mean_f var_f)``).
            K-means and W+ do not depend on a global scale; W- is linear in it, so this
            multiplies W- by ``s`` (the confidence, a min-max normalised W-, is unchanged).
        walk_p: Probability that a DON+Soft negative comes from the similar walk instead of
            the dissimilar draw (0: the dissimilar draw only).
        walk_length: Steps L of the similar walk.
        negatives: The dissimilar draw (see ``walks.py``): ``"confidence"`` draws ``j`` in
            proportion to ``c(anchor, j)``; ``"complement"`` in proportion to
            ``1 - P^L(anchor, j)`` (the paper's ``1 - p``).
        negative_power: ``gamma`` of the confidence draw, ``Q ~ c^gamma``.
        seed: Seed of every random choice.
        local_iters: Maximum Lloyd iterations of the local K-means.
        global_sample_factor: Global K-means subsample is ``factor * N_g`` frames.
        global_sample_iters: Lloyd iterations on that subsample.
        global_full_iters: Lloyd updates over all frames afterwards.
    """

    n_local: int = 5
    n_global: int = 300
    lam: float = 0.1
    w_plus: WPlusKind = "count"
    scale: ScaleKind = "none"
    walk_p: float = 0.0
    walk_length: int = 1
    negatives: NegativeKind = "confidence"
    negative_power: float = 6.0
    seed: int = 0
    local_iters: int = 20
    global_sample_factor: int = 16
    global_sample_iters: int = 20
    global_full_iters: int = 1

    def __post_init__(self) -> None:
        """Raises :class:`GraphOptionError` (a ValueError) naming the field out of range."""
        for name in ("n_local", "n_global", "walk_length", "local_iters",
                     "global_sample_factor", "global_sample_iters"):
            if int(getattr(self, name)) < 1:
                raise GraphOptionError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.global_full_iters < 0:
            raise GraphOptionError(f"global_full_iters must be >= 0, got {self.global_full_iters}")
        if not math.isfinite(self.lam) or self.lam < 0:
            raise GraphOptionError(f"lam must be finite and >= 0, got {self.lam}")
        if not math.isfinite(self.negative_power) or self.negative_power <= 0:
            raise GraphOptionError(
                f"negative_power must be finite and > 0, got {self.negative_power}")
        if not 0.0 <= self.walk_p <= 1.0:
            raise GraphOptionError(f"walk_p must lie in [0, 1], got {self.walk_p}")
        for name, allowed in (("w_plus", ("count", "cooccurrence", "intersection")),
                              ("scale", ("rms", "none")),
                              ("negatives", ("confidence", "complement"))):
            if getattr(self, name) not in allowed:
                raise GraphOptionError(f"{name} must be one of {', '.join(allowed)}, "
                                 f"got {getattr(self, name)!r}")


WALK_FIELDS = ("walk_p", "walk_length", "negatives", "negative_power")
"""The fields of :class:`GraphConfig` that set how the graph is walked, not how it is built."""


def same_build(a: GraphConfig, b: GraphConfig) -> bool:
    """Whether two configurations build the same graph (walk fields aside)."""
    return all(getattr(a, f.name) == getattr(b, f.name)
               for f in dataclasses.fields(GraphConfig) if f.name not in WALK_FIELDS)


def with_walk(config: GraphConfig, walk: GraphConfig) -> GraphConfig:
    """``config`` with the walk fields of ``walk``."""
    return dataclasses.replace(config, **{name: getattr(walk, name) for name in WALK_FIELDS})
