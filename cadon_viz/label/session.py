"""The labelling folder: its journal plus ``session.yaml`` naming the dataset and schema."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cadon_viz.data import layout
from cadon_viz.data.errors import DatasetError

SESSION = "session.yaml"


@dataclass(frozen=True)
class Session:
    folder: Path
    dataset: Path
    schema: Path


def write_session(folder: Path, dataset: Path, schema: Path) -> Session:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    layout.atomic_write_yaml(
        folder / SESSION,
        {"dataset": str(Path(dataset).resolve()), "schema": str(Path(schema).resolve())},
    )
    return Session(folder, Path(dataset), Path(schema))


def read_session(
    folder: Path, dataset: Path | None = None, schema: Path | None = None
) -> Session:
    """The session of a labelling folder; explicit arguments override ``session.yaml``."""
    folder = Path(folder)
    path = folder / SESSION
    saved = layout.read_yaml(path) if path.is_file() else {}
    if not isinstance(saved, dict):
        raise DatasetError(path, "must be a mapping with dataset and schema")
    ds = dataset or (Path(saved["dataset"]) if saved.get("dataset") else None)
    sc = schema or (Path(saved["schema"]) if saved.get("schema") else None)
    if ds is None or sc is None:
        raise DatasetError(
            path, "no dataset/schema recorded for this labelling folder: pass --dataset and "
            "--schema, or start it with `cadon-label serve DATASET --schema S --out FOLDER`"
        )
    return Session(folder, ds, sc)
