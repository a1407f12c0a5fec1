"""The :class:`SimilarityGraph` record and its ``.npz`` file (no pickles).

The graph is built in ``similarity.py``; the record lives here, below the builder, so that
it and its file format import nothing from the builder: import ``SimilarityGraph`` from
this module. The walker (``walks.py``) sits below both and reads a graph through a protocol.

A save writes a temporary file next to the target and renames it over the target, so a reader
never sees a half-written graph. A load checks that every key is present and every shape
agrees, and otherwise raises :class:`GraphFileError` naming the file.
"""

from __future__ import annotations

import dataclasses
import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cadon_viz.data.files import atomic_write_bytes
from cadon_viz.errors import UserError
from cadon_viz.graph.config import GraphConfig, NegativeKind
from cadon_viz.graph.walks import GraphWalker


@dataclass(frozen=True, eq=False)
class SimilarityGraph:
    """The similarity graph and everything needed to inspect or extend it.

    Attributes:
        names: ``n`` node names (scene names).
        W: ``(n, n)`` float64 edge weights ``max(lam W+ - W-, 0)``, zero diagonal.
        W_minus: ``(n, n)`` float64 matched centroid distance per pair and dimension.
        W_plus: ``(n, n)`` float64 global-cluster overlap.
        confidence: ``(n, n)`` float64 min-max normalised W-.
        local_centroids: ``(n, N_l, F)`` float32, zero beyond ``local_counts``.
        local_counts: ``(n,)`` int64 real local centroids per node.
        global_centroids: ``(N_g, F)`` float32.
        global_histograms: ``(n, N_g)`` int64 frames per node and global cluster.
        frame_sequence: ``(N,)`` int64 node of every frame.
        frame_clusters: ``(N,)`` int64 global cluster of every frame.
        labels: Ground-truth category per node (``None`` entries when unknown), or ``None``.
        objects: Ground-truth object instance per node, or ``None``.
        config: The build parameters.
        featuriser: Name of the featuriser that produced the frame features ("" if unknown).
        classes: Optional ``(n,)`` int64 class per node (e.g. from
            :func:`cadon_viz.graph.classes.discover_classes`), or ``None``.
        classes_method: How ``classes`` were obtained ("" if none).
        feature_scale: Global factor applied to the features for W- (1 for ``scale="none"``);
            ``local_centroids`` are in the unscaled feature space.
        diagnostics: Figures measured on the graph (see ``diagnostics.py``), or ``None``.
    """

    names: tuple[str, ...]
    W: np.ndarray
    W_minus: np.ndarray
    W_plus: np.ndarray
    confidence: np.ndarray
    local_centroids: np.ndarray
    local_counts: np.ndarray
    global_centroids: np.ndarray
    global_histograms: np.ndarray
    frame_sequence: np.ndarray
    frame_clusters: np.ndarray
    labels: tuple[str | None, ...] | None = None
    objects: tuple[str | None, ...] | None = None
    config: GraphConfig = GraphConfig()
    featuriser: str = ""
    classes: np.ndarray | None = None
    classes_method: str = ""
    feature_scale: float = 1.0
    diagnostics: dict | None = None

    def __len__(self) -> int:
        return len(self.names)

    def walker(self, p: float | None = None, length: int | None = None,
               negatives: NegativeKind | None = None,
               negative_power: float | None = None) -> GraphWalker:
        """A :class:`cadon_viz.graph.walks.GraphWalker`; unset options from ``config``."""
        return GraphWalker.from_graph(self, p, length, negatives, negative_power)

    def save(self, path) -> None:
        """Writes the graph to ``path`` (.npz) atomically (temp file, then rename)."""
        save_graph(self, path)

    @staticmethod
    def load(path) -> SimilarityGraph:
        """Reads a graph written by :meth:`save`.

        Raises:
            GraphFileError: naming the file, if it is unreadable, incomplete or inconsistent.
        """
        return load_graph(path)

    def config_json(self) -> str:
        return json.dumps(dataclasses.asdict(self.config), sort_keys=True)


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
