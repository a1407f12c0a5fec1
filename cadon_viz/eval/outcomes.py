"""Per-pair and per-click results kept beside an evaluation's figures.

``cadon-viz eval correspondence`` writes ``errors.npz`` (each method's error on each pair)
and ``cadon-viz eval landing`` writes ``outcomes.npz`` (where each click's matches landed)
beside metrics.json and landing.json. A model evaluated later is then paired with one
evaluated earlier on the same pairs or clicks (``cadon-viz eval pair``) without describing
the earlier model's images again. Each file records a key of what was scored (the pairs'
query and target images and keypoints; the clicks and clutter frames): two files are paired
only when their keys agree.
"""

from __future__ import annotations

import hashlib
import io
import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cadon_viz.data.files import atomic_write_bytes
from cadon_viz.errors import UserError

ERRORS_FILE = "errors.npz"
"""Written by ``eval correspondence`` beside metrics.json."""
LANDING_FILE = "outcomes.npz"
"""Written by ``eval landing`` beside landing.json."""
FORMAT = "cadon-viz-eval-outcomes"
VERSION = 1


def scored_key(items: Iterable[object]) -> str:
    """A short sha256 of what was scored, one ``repr``-able item per pair or click."""
    digest = hashlib.sha256()
    for item in items:
        digest.update(repr(item).encode())
        digest.update(b"\n")
    return digest.hexdigest()[:16]


def pairs_key(pairs: Sequence) -> str:
    """Key of correspondence pairs (:class:`cadon_viz.eval.pairs.EvalPair`)."""
    return scored_key((p.query_image, tuple(map(float, p.query_uv)), p.keypoint,
                       p.target_image) for p in pairs)


def clicks_key(clicks: Sequence, targets: Sequence) -> str:
    """Key of landing clicks and their clutter frames (:mod:`cadon_viz.eval.landing`)."""
    return scored_key([*((c.scene, c.frame, tuple(map(int, c.uv)), c.training) for c in clicks),
                       *((t.scene, t.frame) for t in targets)])


@dataclass(frozen=True)
class Scored:
    """One evaluation's per-pair (or per-click) arrays, by part and method.

    Attributes:
        what: ``"correspondence"`` or ``"landing"``.
        keys: Part -> key of what was scored. Correspondence parts are target kinds
            (``single_object``, ``multi_object``); landing parts are searches (``clicks``,
            ``clicks_above_table``, ``clicks_object_pixels``), all on the same clicks.
        arrays: Part -> method name -> array: a correspondence error per pair, or a landing
            outcome per click and clutter frame (:data:`cadon_viz.eval.landing_rates.OUTCOMES`).
        extra: Part -> name -> array shared by the part's methods: the pairs' query
            clusters (``clusters``), the clicks' training flags (``training``).
    """

    what: str
    keys: Mapping[str, str]
    arrays: Mapping[str, Mapping[str, np.ndarray]]
    extra: Mapping[str, Mapping[str, np.ndarray]]


def save_scored(path: Path, scored: Scored) -> None:
    """Writes ``scored`` to ``path`` (npz, no pickles) through a temporary file."""
    names = {part: list(methods) for part, methods in scored.arrays.items()}
    extras = {part: list(items) for part, items in scored.extra.items()}
    meta = {"format": FORMAT, "version": VERSION, "what": scored.what, "keys": dict(scored.keys),
            "methods": names, "extra": extras}
    arrays = {"meta": np.array(json.dumps(meta))}
    for part, methods in scored.arrays.items():
        arrays |= {f"{part}/m{i}": np.asarray(a) for i, a in enumerate(methods.values())}
    for part, items in scored.extra.items():
        arrays |= {f"{part}/x{i}": np.asarray(a) for i, a in enumerate(items.values())}
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    atomic_write_bytes(path, buffer.getvalue())


def load_scored(path: Path) -> Scored:
    """Reads a file :func:`save_scored` wrote.

    Raises:
        UserError: naming ``path`` if it is missing or not such a file.
    """
    if not path.is_file():
        raise UserError(f"{path}: no such file (an evaluation's --out folder holds it once "
                        "`cadon-viz eval correspondence` or `eval landing` has run there)")
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            if meta.get("format") != FORMAT:
                raise ValueError(f"not a {FORMAT} file")
            arrays = {part: {name: data[f"{part}/m{i}"] for i, name in enumerate(names)}
                      for part, names in meta["methods"].items()}
            extra = {part: {name: data[f"{part}/x{i}"] for i, name in enumerate(names)}
                     for part, names in meta["extra"].items()}
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise UserError(f"{path}: not a readable results file ({e})") from None
    if meta.get("version", 0) > VERSION:
        raise UserError(f"{path}: written by a newer cadon-viz (version {meta['version']})")
    return Scored(meta["what"], meta["keys"], arrays, extra)


LANDING_PARTS = {"clicks": "outcomes", "clicks_above_table": "foreground_outcomes",
                 "clicks_object_pixels": "masked_outcomes"}
"""Landing part -> the :class:`~cadon_viz.eval.landing_rates.LandingResult` field it keeps."""


def landing_scored(results: Sequence, clicks: Sequence, targets: Sequence) -> Scored:
    """What ``eval landing`` keeps of its results: every search a model was scored with."""
    key = clicks_key(clicks, targets)
    training = np.array([c.training for c in clicks], dtype=bool)
    arrays = {part: {r.model: np.asarray(getattr(r, field), np.int8) for r in results
                     if getattr(r, field) is not None}  # outcome codes -1..4
              for part, field in LANDING_PARTS.items()}
    arrays = {part: methods for part, methods in arrays.items() if methods}
    return Scored("landing", dict.fromkeys(arrays, key), arrays,
                  {part: {"training": training} for part in arrays})
