"""``cadon-label serve | export | import | stats``."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import tyro


def export(
    out: tyro.conf.Positional[Path],
    labels: Path | None = None,
    dataset: Path | None = None,
    schema: Path | None = None,
    format: Literal["keypoints", "coco"] = "keypoints",
    regenerate: bool = False,
) -> int:
    """Writes the labels as a validated keypoints.json (or COCO keypoints).

    The dataset is checked against the fingerprint recorded in session.yaml; a missing
    one is reported with the `cadon-viz generate` command that recreates it.

    Args:
        out: Output file, e.g. labelling/demo/keypoints.json.
        labels: Labelling folder holding journal.jsonl (default: the folder of OUT).
        dataset: Dataset folder (default: recorded in the folder's session.yaml).
        schema: Schema yaml (default: recorded in session.yaml).
        format: keypoints (our schema, docs/keypoints.md) or coco.
        regenerate: Recreate a missing dataset with its recorded generator recipe first.
    """
    import json
    from dataclasses import replace

    from cadon_viz.data import DatasetError
    from cadon_viz.data.files import atomic_write_text
    from cadon_viz.data.keypoints import parse_keypoints, save_keypoints, to_coco
    from cadon_viz.label.export import export_keypoints
    from cadon_viz.label.schema import load_schema
    from cadon_viz.label.session import open_dataset, read_session, relative_to

    folder = labels or out.parent
    try:
        _writable_file(out)
        session = read_session(folder, dataset, schema)
        store = _existing_store(folder)
        ds = open_dataset(session, regenerate)
        content = export_keypoints(store.labels(), ds, load_schema(session.schema))
        content = replace(content, dataset=relative_to(out.parent, ds.root))
        if format == "coco":
            parse_keypoints(content.to_dict(), out)  # validate before converting
            atomic_write_text(out, json.dumps(to_coco(content), indent=1) + "\n")
        else:
            save_keypoints(out, content)
    except DatasetError as e:
        print(f"ERROR {e}")
        return 1
    except OSError as e:
        print(f"ERROR {out}: cannot write it ({e.strerror or e})")
        return 1
    print(f"wrote {out}: {len(content.images)} images, {len(content.instances)} instances, "
          f"{len(content.keypoints)} keypoints")
    return 0


def _writable_file(path: Path) -> None:
    """Refuses an output path that is a folder, or whose folder cannot be written."""
    import os

    from cadon_viz.data import DatasetError

    if path.is_dir():
        raise DatasetError(path, "is a folder; give the file to write, e.g. "
                                 f"{path / 'keypoints.json'}")
    _writable_folder(path.parent if str(path.parent) else Path("."))
    if path.exists() and not os.access(path, os.W_OK):
        raise DatasetError(path, "file is read-only")


def _writable_folder(folder: Path) -> None:
    """Refuses a folder (or its nearest existing parent) that this user cannot write."""
    import os
    import tempfile

    from cadon_viz.data import DatasetError

    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise DatasetError(existing, "is not a folder")
    try:  # os.access says yes to root on a read-only file system; a real write tells
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as e:
        raise DatasetError(existing, f"folder is not writable ({e.strerror or e})") from None
    if not os.access(existing, os.W_OK | os.X_OK):
        raise DatasetError(existing, "folder is not writable")


def _existing_store(folder: Path):
    """The store of a labelling folder that must already exist (export, stats)."""
    from cadon_viz.data import DatasetError
    from cadon_viz.label.store import JOURNAL, LabelStore

    if not (folder / JOURNAL).is_file():
        raise DatasetError(folder / JOURNAL, "no labels here yet (label with `cadon-label "
                                             "serve`, or `cadon-label import`)")
    return LabelStore(folder)


def import_(
    source: tyro.conf.Positional[Path],
    labels: Path,
    dataset: Path | None = None,
    schema: Path | None = None,
    category: str | None = None,
) -> int:
    """Imports keypoints.json or a Dense Object Nets annotation yaml into a labelling folder.

    Every keypoint is checked against the dataset (scene, frame, position inside the
    image) and the schema before anything is written; one bad keypoint refuses the file.

    Args:
        source: keypoints.json, or a .yaml list of image_a/image_b pixel pairs.
        labels: Labelling folder to import into.
        dataset: Dataset folder (default: session.yaml, else the one keypoints.json
            records); recorded in session.yaml with --schema.
        schema: Schema yaml (needed for Dense Object Nets yaml).
        category: Category of the objects in a Dense Object Nets yaml.
    """
    from cadon_viz.data import Dataset, DatasetError
    from cadon_viz.label.importing import check_edits, edits_from_don_yaml, edits_from_keypoints
    from cadon_viz.label.schema import load_schema
    from cadon_viz.label.session import SESSION, open_dataset, read_session, write_session
    from cadon_viz.label.store import LabelStore

    try:
        _writable_folder(labels)
        session = None
        if (labels / SESSION).is_file() or (dataset is not None and schema is not None):
            session = read_session(labels, dataset, schema)
        schema_path = session.schema if session is not None else schema
        sch = load_schema(schema_path) if schema_path is not None else None
        if source.suffix == ".json":
            edits, root = edits_from_keypoints(source)
        else:
            if sch is None:
                raise DatasetError(source, "a Dense Object Nets yaml needs --schema (or a "
                                           "labelling folder that records one)")
            if category is None:
                raise DatasetError(source, "a Dense Object Nets yaml needs --category")
            edits, root = edits_from_don_yaml(source, sch, category), None
        if session is not None:
            ds = open_dataset(session)
        elif dataset is not None or root is not None:
            ds = Dataset.open(dataset or root)
        else:
            raise DatasetError(source, "no dataset to check the keypoints against: pass "
                                       "--dataset")
        check_edits(edits, ds, sch, source)  # all of it is checked before any is written
        if dataset is not None and schema is not None:
            write_session(labels, ds, schema)
        LabelStore(labels).apply_many(edits)  # one append: whole, or a JournalError
    except DatasetError as e:
        print(f"ERROR {e}")
        return 1
    except OSError as e:
        print(f"ERROR {e.filename or labels}: cannot write it ({e.strerror or e}); no "
              "keypoint was imported")
        return 1
    print(f"imported {len(edits)} keypoints into {labels}")
    return 0


def stats(
    labels: tyro.conf.Positional[Path], dataset: Path | None = None, schema: Path | None = None
) -> int:
    """Prints labelling progress: labelled / expected keypoints per image and overall.

    Args:
        labels: Labelling folder.
        dataset: Dataset folder (default: from session.yaml).
        schema: Schema yaml (default: from session.yaml).
    """
    from cadon_viz.data import DatasetError
    from cadon_viz.label.progress import progress
    from cadon_viz.label.schema import load_schema
    from cadon_viz.label.session import open_dataset, read_session
    from cadon_viz.label.store import LabelStore

    try:
        session = read_session(labels, dataset, schema)
        rows = progress(LabelStore(labels), open_dataset(session),
                        load_schema(session.schema))
    except DatasetError as e:
        print(f"ERROR {e}")
        return 1
    done = sum(min(r.labelled, r.expected) for r in rows)
    total = sum(r.expected for r in rows)
    for r in rows:
        mark = "done" if r.labelled >= r.expected else "todo"
        print(f"{mark}  {r.scene} frame {r.frame}: {r.labelled}/{r.expected}")
    complete = sum(r.labelled >= r.expected for r in rows)
    print(f"overall: {done}/{total} keypoints, {complete}/{len(rows)} images complete")
    return 0


def serve(
    dataset: tyro.conf.Positional[Path],
    schema: Path,
    out: Path,
    host: str = "127.0.0.1",
    port: int = 8080,
    annotator: str | None = None,
    kinds: Literal["all", "multi_object", "single_object"] = "all",
    allow_origin: list[str] = [],  # noqa: B006 - tyro reads the default; it is never mutated
) -> int:
    """Serves the labelling tool: the viser app in labelling mode (localhost by default).

    Every edit is appended to OUT/journal.jsonl and fsynced before the browser shows
    "Saved"; OUT/session.yaml records the dataset and schema for export / import / stats.

    Args:
        dataset: Dataset folder in the Dense Object Nets layout.
        schema: Schema yaml naming each category's keypoints (labelling/schemas/NAME.yaml).
        out: Labelling folder (journal.jsonl, session.yaml), e.g. labelling/NAME/.
        host: Interface to bind; give 0.0.0.0 only to serve other machines.
        port: TCP port.
        annotator: Name recorded with each label (default: $USER); editable in the browser.
        kinds: Which scenes to offer: all (multi-object first), multi_object, single_object.
        allow_origin: Further origins (scheme://host:port) whose pages may connect, e.g.
            http://myhost:8080; pages of any other site are refused.
    """
    from cadon_viz.data import Dataset, DatasetError
    from cadon_viz.errors import OptionError
    from cadon_viz.label.context import LabelContext
    from cadon_viz.label.panel import LabelPanel
    from cadon_viz.label.schema import load_schema
    from cadon_viz.label.session import write_session
    from cadon_viz.label.store import LabelStore
    from cadon_viz.viz.address_check import check_listen
    from cadon_viz.viz.app import App
    from cadon_viz.viz.context import AppContext
    from cadon_viz.web_origin import check_allow_origins

    try:
        check_listen(host, port)
        check_allow_origins(allow_origin)
        ds = Dataset.open(dataset)
        sch = load_schema(schema)
        _writable_folder(out)
        store = LabelStore(out)
        labels = LabelContext(ds, sch, store, annotator or _user(), kinds)
        if not labels.images():
            raise DatasetError(ds.root, f"no {kinds} scenes to label")
        write_session(out, ds, schema)
    except (DatasetError, OptionError) as e:
        print(f"ERROR {e}")
        return 1
    except OSError as e:  # e.g. a full disk while session.yaml is written
        print(f"ERROR {e.filename or out}: cannot write it ({e.strerror or e})")
        return 1
    ctx = AppContext.create(ds, [])
    app = App(ctx, host=host, port=port, allow_origins=allow_origin,
              panels={"Label": lambda c, client, _session: LabelPanel(c, client, labels)})
    if app.port != port:  # taken between the check and viser's bind: viser moved on
        app.server.stop()
        print(f"ERROR --port {port}: already in use (another program took it)")
        return 1
    labels.watch(lambda: [s.panels["Label"] for s in app.sessions().values()])
    print(f"cadon-label serving {ds.root} at {app.url}, labels in {out} "
          f"({len(store.labels())} so far; Ctrl+C stops)", flush=True)
    try:
        app.wait()
    finally:
        labels.stop()
    return 0


def _user() -> str:
    import getpass

    try:
        return getpass.getuser()
    except (KeyError, OSError):
        return "unknown"
