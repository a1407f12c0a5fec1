"""Files written whole or not at all, and YAML read and written the same way everywhere.

Every writer writes a temporary file beside the target (``.<name>.<random>.tmp``) and
renames it into place, so an interrupted writer never leaves a half-written file; every
reader raises :class:`DatasetError` naming the file.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import yaml

from cadon_viz.data.errors import DatasetError

_UMASK = os.umask(0)
os.umask(_UMASK)
FILE_MODE = 0o666 & ~_UMASK  # what open() gives a new file; mkstemp gives 0600


def atomic_write_bytes(path: Path, data: bytes, fsync: bool = False) -> None:
    """Writes ``data`` to ``path`` through a temporary file and a rename.

    A reader, or the next run after a kill, sees the old file or the new one, never a
    mix. ``fsync=True`` also survives a power cut (at about 8 ms a file here); dataset
    frames skip it, label saves use it.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, FILE_MODE)  # files should read like any other
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            if fsync:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str, fsync: bool = False) -> None:
    atomic_write_bytes(path, text.encode("utf-8"), fsync)


def atomic_write_yaml(path: Path, data: Any, fsync: bool = False) -> None:
    atomic_write_text(path, dump_yaml(data), fsync)


# libyaml's safe loader and dumper where PyYAML was built with it (about 8x faster)
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_YAML_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def dump_yaml(data: Any) -> str:
    return yaml.dump(data, Dumper=_YAML_DUMPER, sort_keys=False, default_flow_style=None)


def load_yaml(text: str) -> Any:
    """Parses yaml text with the safe loader (raises ``yaml.YAMLError``)."""
    return yaml.load(text, Loader=_YAML_LOADER)


def read_yaml(path: Path) -> Any:
    path = Path(path)
    if not path.is_file():
        raise DatasetError(path, "file is missing")
    try:
        return load_yaml(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as e:
        where = getattr(e, "problem_mark", None)
        at = f" (line {where.line + 1})" if where is not None else ""
        raise DatasetError(path, f"malformed YAML{at}: {getattr(e, 'problem', e)}") from None
    except UnicodeDecodeError:
        raise DatasetError(path, "not a text file") from None
