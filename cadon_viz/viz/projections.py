"""Where each model's descriptor-colour projection comes from, and where it is kept.

A checkpoint ``<stem>.safetensors`` gets ``<stem>.projection.json`` beside it:
read on every start when it is there (and was fitted to these weights), else
fitted once on object and background pixels of the model's training frames (the
dataset its card names under ``data``, when that is at hand, else the app's
dataset) and written atomically. Models without a file (the stand-ins, in-memory
networks) are fitted once per app start and kept in memory.

Fitting runs the network on a few frames, so it happens at start in a background
thread (:meth:`ProjectionStore.fit_in_background`) or at selection time, never on
a click; clicks use :meth:`ProjectionStore.peek` only.
"""

from __future__ import annotations

import hashlib
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cadon_viz.viz.descriptor_colours import (
    Projection,
    fit_projection,
    load_projection,
    sample_pixels,
    save_projection,
)

if TYPE_CHECKING:
    from cadon_viz.data.scene import Dataset, Frame
    from cadon_viz.viz.models import NamedModel

SUFFIX = ".projection.json"
FIT_FRAMES = 16
PIXELS_PER_SIDE = 1500  # object pixels and as many background pixels, per frame


def projection_path(stem: Path) -> Path:
    """``<stem>.projection.json`` for checkpoint stem ``<stem>`` (no ``.safetensors``)."""
    stem = Path(stem)
    return stem.with_name(stem.name + SUFFIX)


def weights_hash(stem: Path) -> str | None:
    """SHA-256 of ``<stem>.safetensors``, or None when there is no such file."""
    path = Path(stem).with_name(Path(stem).name + ".safetensors")
    if not path.is_file():
        return None
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _open(path: Path) -> Dataset | None:
    from cadon_viz.data import Dataset, DatasetError

    try:
        return Dataset.open(path) if path.is_dir() else None
    except (DatasetError, OSError):
        return None


def training_dataset(meta: dict[str, Any], stem: Path | None) -> Dataset | None:
    """The dataset a checkpoint's card names under ``data``, if it is at hand here
    (as given, or relative to the checkpoint's folder or the one above it)."""
    data = meta.get("data")
    if not isinstance(data, str) or not data:
        return None
    given = Path(data)
    candidates = [given]
    if not given.is_absolute() and stem is not None:
        candidates += [Path(stem).parent / given, Path(stem).parent.parent / given]
    for path in candidates:
        ds = _open(path)
        if ds is not None:
            return ds
    return None


def fit_frames(dataset: Dataset, most: int = FIT_FRAMES) -> list[Frame]:
    """Up to ``most`` frames, evenly spaced, of the training sequences (all scenes when
    the dataset has none)."""
    from cadon_viz.data.scene import evenly_spaced

    scenes = dataset.training_sequences() or list(dataset)
    return evenly_spaced([f for s in scenes for f in s.frames], most)


def fit_on_frames(model: NamedModel, frames: Sequence[Frame], info: dict[str, Any],
                  per_side: int = PIXELS_PER_SIDE, seed: int = 0) -> Projection:
    """Describes ``frames`` and fits the projection to their object and background pixels."""
    rng = np.random.default_rng(seed)
    samples = []
    for frame in frames:
        desc = model.model.describe(np.asarray(frame.rgb())[None])[0]
        samples.append(sample_pixels(desc, frame.mask(), per_side, rng))
    x = np.concatenate(samples)
    return fit_projection(x, {**info, "frames": len(frames), "pixels": int(len(x))})


class ProjectionStore:
    """Each model's projection: loaded or fitted once, then shared by every client.

    Args:
        dataset: The app's dataset (fitted on when a model's training set is not at hand).
        models: The app's models; a model's ``path`` (checkpoint stem) says where its
            projection file lives.

    Attributes:
        fits: How many times each model's projection was fitted (tests).
        loads: How many times each model's projection was read from its file (tests).
    """

    def __init__(self, dataset: Dataset, models: Sequence[NamedModel]):
        self.dataset = dataset
        self.models = {m.name: m for m in models}
        self._done: dict[str, Projection] = {}
        self._locks = {name: threading.Lock() for name in self.models}
        self.fits: dict[str, int] = dict.fromkeys(self.models, 0)
        self.loads: dict[str, int] = dict.fromkeys(self.models, 0)
        self.errors: dict[str, str] = {}

    def peek(self, name: str) -> Projection | None:
        """The model's projection if it is ready (never loads or fits)."""
        return self._done.get(name)

    def get(self, name: str) -> Projection:
        """The model's projection, read from its file or fitted (and saved) the first time."""
        done = self._done.get(name)
        if done is not None:
            return done
        with self._locks[name]:
            if name not in self._done:
                self._done[name] = self._load_or_fit(self.models[name])
            return self._done[name]

    def fit_in_background(self) -> threading.Thread:
        """Gets every model's projection in a daemon thread (the app's start)."""
        def run() -> None:
            for name in self.models:
                try:
                    self.get(name)
                except Exception as e:  # noqa: BLE001 - colours must never stop the app
                    self.errors[name] = f"{type(e).__name__}: {e}"
                    print(f"WARNING descriptor colours of {name}: {self.errors[name]}")

        thread = threading.Thread(target=run, name="cadon-viz-projections", daemon=True)
        thread.start()
        return thread

    def _load_or_fit(self, model: NamedModel) -> Projection:
        stem = getattr(model, "path", None)
        digest = weights_hash(stem) if stem is not None else None
        path = projection_path(stem) if stem is not None else None
        if path is not None and path.is_file():
            try:
                proj = load_projection(path)
            except (OSError, ValueError) as e:
                print(f"WARNING {path}: {e}; fitting it again")
            else:
                if proj.info.get("weights_sha256") == digest:
                    self.loads[model.name] += 1
                    return proj
                print(f"WARNING {path} was fitted to other weights; fitting it again")
        meta = dict(getattr(model.model, "meta", {}) or {})
        dataset = training_dataset(meta, stem) or self.dataset
        info = {"model": model.name, "dataset": str(dataset.root), "weights_sha256": digest,
                "sampled": "object and background pixels, equally"}
        proj = fit_on_frames(model, fit_frames(dataset), info)
        self.fits[model.name] += 1
        if path is not None:
            try:
                save_projection(path, proj)
            except OSError as e:  # a read-only checkpoint folder: keep it in memory
                print(f"WARNING could not save {path}: {e}")
        return proj
