"""The labelling folder: its journal plus ``session.yaml`` naming the dataset and schema.

``session.yaml`` names both portably (paths relative to the labelling folder) and
records the dataset's generator recipe (:mod:`cadon_viz.label.recipe`) and fingerprint
(:mod:`cadon_viz.label.fingerprint`)::

    format: cadon-label.session/2
    dataset:
      path: ../../data/label-bench
      generator: {preset: cans-books, seed: 0, width: 320, height: 240}
      fingerprint: sha256:...
    schema: ../schemas/shipped.yaml

A missing dataset is reported with the ``cadon-viz generate`` command that recreates it
(:func:`open_dataset` runs it on request); an existing one that differs from the
fingerprint is refused. Files of the first format (absolute paths, no fingerprint) are
still read.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cadon_viz.data.errors import DatasetError
from cadon_viz.data.files import atomic_write_yaml, read_yaml
from cadon_viz.data.scene import Dataset
from cadon_viz.label.fingerprint import check_matches, fingerprint
from cadon_viz.label.recipe import Recipe, recipe_of

SESSION = "session.yaml"
FORMAT = "cadon-label.session/2"


@dataclass(frozen=True)
class Session:
    """Where a labelling folder's dataset and schema are, and how to check the dataset.

    Attributes:
        folder: The labelling folder.
        dataset: Dataset root (resolved against the folder, or as given on the command
            line).
        schema: Schema yaml.
        fingerprint: The dataset's recorded fingerprint (None in first-format files).
        recipe: The generator settings that recreate the dataset, when it was generated.
    """

    folder: Path
    dataset: Path
    schema: Path
    fingerprint: str | None = None
    recipe: Recipe | None = None


def _resolve(folder: Path, recorded: str) -> Path:
    path = Path(recorded)
    return path if path.is_absolute() else Path(os.path.normpath(folder / path))


def _parse(folder: Path, raw: Any, path: Path) -> dict[str, Any]:
    """``{dataset, schema, fingerprint, recipe}`` from a parsed session.yaml."""
    if not isinstance(raw, dict):
        raise DatasetError(path, "must be a mapping with dataset and schema")
    out: dict[str, Any] = {"dataset": None, "schema": None, "fingerprint": None, "recipe": None}
    ds = raw.get("dataset")
    if isinstance(ds, dict):
        if not isinstance(ds.get("path"), str):
            raise DatasetError(path, "dataset.path must be a path string")
        out["dataset"] = _resolve(folder, ds["path"])
        if ds.get("fingerprint") is not None:
            if not str(ds["fingerprint"]).startswith("sha256:"):
                raise DatasetError(path, "dataset.fingerprint must read sha256:<hex>")
            out["fingerprint"] = str(ds["fingerprint"])
        if ds.get("generator") is not None:
            out["recipe"] = Recipe.from_dict(ds["generator"], path)
    elif isinstance(ds, str):
        out["dataset"] = _resolve(folder, ds)
    elif ds is not None:
        raise DatasetError(path, "dataset must be a path or a mapping with path")
    if raw.get("schema") is not None:
        if not isinstance(raw["schema"], str):
            raise DatasetError(path, "schema must be a path string")
        out["schema"] = _resolve(folder, raw["schema"])
    return out


def write_session(folder: Path, dataset: Dataset | Path, schema: Path) -> Session:
    """Records ``dataset`` (relative path, recipe, fingerprint) and ``schema``.

    Raises:
        DatasetError: if the folder already records another dataset's fingerprint.
    """
    folder = Path(folder)
    ds = dataset if isinstance(dataset, Dataset) else Dataset.open(dataset)
    path = folder / SESSION
    old = _parse(folder, read_yaml(path), path) if path.is_file() else {}
    if old.get("fingerprint"):
        check_matches(ds, old["fingerprint"], old.get("recipe"), path)
    recipe = recipe_of(ds)
    entry: dict[str, Any] = {"path": relative_to(folder, ds.root)}
    if recipe is not None:
        entry["generator"] = recipe.to_dict()
    entry["fingerprint"] = fingerprint(ds)
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_yaml(path, {"format": FORMAT, "dataset": entry,
                                    "schema": relative_to(folder, schema)})
    return Session(folder, Path(ds.root), Path(schema), entry["fingerprint"], recipe)


def read_session(
    folder: Path, dataset: Path | None = None, schema: Path | None = None
) -> Session:
    """The session of a labelling folder; explicit arguments override ``session.yaml``
    (the recorded fingerprint still applies to a ``dataset`` given here)."""
    folder = Path(folder)
    path = folder / SESSION
    saved = _parse(folder, read_yaml(path), path) if path.is_file() else {}
    ds = dataset or saved.get("dataset")
    sc = schema or saved.get("schema")
    if ds is None or sc is None:
        raise DatasetError(
            path, "no dataset/schema recorded for this labelling folder: pass --dataset and "
            "--schema, or start it with `cadon-label serve DATASET --schema S --out FOLDER`"
        )
    return Session(folder, Path(ds), Path(sc), saved.get("fingerprint"), saved.get("recipe"))


def open_dataset(session: Session, regenerate: bool = False) -> Dataset:
    """The session's dataset, checked against its fingerprint.

    Args:
        session: From :func:`read_session`.
        regenerate: Run the recorded ``cadon-viz generate`` recipe when the dataset
            folder does not exist.

    Raises:
        DatasetError: for a missing dataset (with the command that recreates it) or one
            that is not the labelled dataset.
    """
    root = session.dataset
    if not root.is_dir():
        if session.recipe is None:
            raise DatasetError(root, "dataset folder does not exist (the labelling folder "
                                     "records no generator recipe): pass --dataset")
        command = session.recipe.command(root)
        if not regenerate:
            raise DatasetError(root, f"dataset folder does not exist; recreate it with "
                                     f"`{command}` (or add --regenerate to run it)")
        print(f"recreating the dataset: {command}", flush=True)
        _generate(root, session.recipe)
    ds = Dataset.open(root)
    if session.fingerprint:
        check_matches(ds, session.fingerprint, session.recipe, session.folder / SESSION)
    return ds


def _generate(root: Path, recipe: Recipe) -> None:
    from cadon_viz.sim.presets import generate_dataset

    try:
        generate_dataset(root, recipe.preset, recipe.seed, recipe.width, recipe.height,
                         recipe.meshes, recipe.categories)
    except ValueError as e:
        raise DatasetError(root, f"cannot recreate the dataset: {e}") from None


def relative_to(folder: Path, target: Path) -> str:
    """``target`` as a POSIX path relative to ``folder`` (both made absolute first), as the
    session file and an exported keypoints.json record it."""
    return Path(os.path.relpath(os.path.abspath(target), os.path.abspath(folder))).as_posix()
