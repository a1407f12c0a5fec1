"""Saving and loading :class:`SimilarityGraph` as ``.npz`` (no pickles).

A save writes a temporary file next to the target and renames it over the target, so a reader
never sees a half-written graph. A load checks that every key is present and every shape
agrees, and otherwise raises :class:`GraphFileError` naming the file.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np

from cadon_viz.data.layout import atomic_write_bytes
from cadon_viz.errors import UserError
from cadon_viz.graph.similarity import GraphConfig, SimilarityGraph

FORMAT_VERSION = 1
_ARRAYS = (
    "W", "W_minus", "W_plus", "confidence", "local_centroids", "local_counts",
    "global_centroids", "global_histograms", "frame_sequence", "frame_clusters",
)
_REQUIRED = ("format_version", "names", "config", "featuriser", *_ARRAYS)


class GraphFileError(UserError, ValueError):
    """A graph file that cannot be read; the message starts with its path.

    A :class:`cadon_viz.errors.UserError` (one ERROR line from every command) and a
    ``ValueError``, so callers that catch bad input values catch it too.
    """

    def __init__(self, path: Path | str, reason: str):
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


def _labels_out(values: tuple[str | None, ...] | None) -> tuple[np.ndarray, np.ndarray]:
    if values is None:
        return np.zeros(0, dtype=str), np.zeros(0, dtype=bool)
    known = np.array([v is not None for v in values], dtype=bool)
    return np.array(["" if v is None else str(v) for v in values], dtype=str), known


def _labels_in(values: np.ndarray, known: np.ndarray, n: int, path: Path, key: str):
    if known.size == 0 and values.size == 0:
        return None
    if values.shape != (n,) or known.shape != (n,):
        raise GraphFileError(path, f"{key} has shape {values.shape}, expected ({n},)")
    pairs = zip(values.tolist(), known.tolist(), strict=True)
    return tuple(str(v) if k else None for v, k in pairs)


def save_graph(graph: SimilarityGraph, path: Path | str) -> None:
    """Writes ``graph`` to ``path`` atomically (parent folders are created)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    labels, labels_known = _labels_out(graph.labels)
    objects, objects_known = _labels_out(graph.objects)
    payload = {key: np.asarray(getattr(graph, key)) for key in _ARRAYS}
    payload.update(
        format_version=np.array(FORMAT_VERSION),
        names=np.array(graph.names, dtype=str),
        config=np.array(graph.config_json()),
        featuriser=np.array(graph.featuriser),
        labels=labels,
        labels_known=labels_known,
        objects=objects,
        objects_known=objects_known,
        classes=np.zeros(0, np.int64) if graph.classes is None else np.asarray(graph.classes),
        classes_method=np.array(graph.classes_method),
        feature_scale=np.array(float(graph.feature_scale)),
        diagnostics=np.array(json.dumps(graph.diagnostics or {}, sort_keys=True)),
    )
    buffer = io.BytesIO()
    np.savez(buffer, **payload)
    atomic_write_bytes(path, buffer.getvalue())


def _check_shape(path: Path, key: str, array: np.ndarray, shape: tuple) -> None:
    if array.ndim != len(shape) or any(
        s is not None and a != s for a, s in zip(array.shape, shape, strict=True)
    ):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise GraphFileError(path, f"{key} has shape {array.shape}, expected {want}")


def load_graph(path: Path | str) -> SimilarityGraph:
    """Reads a graph written by :func:`save_graph`.

    Raises:
        GraphFileError: if the file is missing, not an npz archive, lacks keys, has
            inconsistent shapes or an unknown format version.
    """
    path = Path(path)
    if not path.is_file():
        raise GraphFileError(path, "graph file does not exist")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {key: z[key] for key in z.files}
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as e:
        raise GraphFileError(path, f"not a readable graph .npz file ({e})") from None
    missing = [key for key in _REQUIRED if key not in data]
    if missing:
        raise GraphFileError(path, f"missing key(s) {', '.join(missing)} (not a similarity graph?)")
    version = int(data["format_version"])
    if version != FORMAT_VERSION:
        raise GraphFileError(path, f"format version {version}, this code reads {FORMAT_VERSION}")
    names = tuple(str(v) for v in data["names"].tolist())
    n = len(names)
    lc, gc = data["local_centroids"], data["global_centroids"]
    if lc.ndim != 3 or gc.ndim != 2:
        raise GraphFileError(path, "local_centroids must be 3-D and global_centroids 2-D")
    dim, n_global = lc.shape[2], gc.shape[0]
    n_frames = data["frame_sequence"].shape[0] if data["frame_sequence"].ndim == 1 else -1
    shapes = {
        "W": (n, n), "W_minus": (n, n), "W_plus": (n, n), "confidence": (n, n),
        "local_centroids": (n, None, dim), "local_counts": (n,), "global_centroids": (None, dim),
        "global_histograms": (n, n_global), "frame_sequence": (None,),
        "frame_clusters": (n_frames,),
    }
    for key, shape in shapes.items():
        _check_shape(path, key, data[key], shape)
    classes = data.get("classes", np.zeros(0, np.int64))
    if classes.size:
        _check_shape(path, "classes", classes, (n,))
    try:
        config = GraphConfig(**json.loads(str(data["config"])))
    except (TypeError, ValueError, AttributeError) as e:
        raise GraphFileError(path, f"bad config ({e})") from None
    return SimilarityGraph(
        names=names,
        **{key: data[key] for key in _ARRAYS},
        labels=_labels_in(data.get("labels", np.zeros(0, str)),
                          data.get("labels_known", np.zeros(0, bool)), n, path, "labels"),
        objects=_labels_in(data.get("objects", np.zeros(0, str)),
                           data.get("objects_known", np.zeros(0, bool)), n, path, "objects"),
        config=config,
        featuriser=str(data["featuriser"]),
        classes=classes.astype(np.int64) if classes.size else None,
        classes_method=str(data.get("classes_method", np.array(""))),
        feature_scale=float(data.get("feature_scale", np.array(1.0))),
        diagnostics=_diagnostics_in(data, path),
    )


def _diagnostics_in(data: dict, path: Path) -> dict | None:
    if "diagnostics" not in data:
        return None
    try:
        value = json.loads(str(data["diagnostics"]))
    except ValueError as e:
        raise GraphFileError(path, f"bad diagnostics ({e})") from None
    if not isinstance(value, dict):
        raise GraphFileError(path, "diagnostics must be a JSON object")
    return value or None
