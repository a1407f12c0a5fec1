"""The generator settings a dataset folder records, and the check that a run agrees.

Every generated scene records ``ground_truth.generator`` (preset, seed, image size and
user mesh folder) in its ``scene.yaml``. Generating into a folder resumes it, which is
only right when the settings are the same: another seed or size would leave the old
scenes beside new ones, at another resolution.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from cadon_viz.data import layout
from cadon_viz.data.errors import DatasetError
from cadon_viz.data.files import read_yaml
from cadon_viz.errors import OptionError

KEYS = ("preset", "seed", "width", "height", "meshes")


def recorded(scene_dir: Path) -> dict[str, Any] | None:
    """The generator settings in a scene's ``scene.yaml``; None if it records none."""
    meta_file = layout.scene_meta_path(scene_dir)
    if not meta_file.is_file():
        return None
    try:
        generator = read_yaml(meta_file)["ground_truth"]["generator"]
    except (DatasetError, KeyError, TypeError):
        return None
    return generator if isinstance(generator, dict) else None


def differences(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """``"seed 0 (now 1)"`` for each setting that differs between two records."""
    return [f"{k} {old.get(k)} (now {new.get(k)})" for k in KEYS if old.get(k) != new.get(k)]


def conflicts(out: Path, wanted: dict[str, Any]) -> dict[Path, list[str]]:
    """Scene folders under ``out`` generated with other settings, with what differs."""
    out = Path(out)
    if not out.is_dir():
        return {}
    found = {}
    for scene_dir in sorted(p for p in out.iterdir() if p.is_dir()):
        old = recorded(scene_dir)
        if old is not None and (diff := differences(old, wanted)):
            found[scene_dir] = diff
    return found


def check_or_replace(out: Path, wanted: dict[str, Any], force: bool) -> int:
    """Refuses a folder generated with other settings, or with ``force`` removes the
    scenes that were (they are generated again with ``wanted``).

    Returns:
        How many scene folders were removed.

    Raises:
        OptionError: naming ``--out``, the first conflicting scene and what differs,
            when there are conflicts and ``force`` is False.
    """
    found = conflicts(out, wanted)
    if found and not force:
        first, diff = next(iter(found.items()))
        others = f" and {len(found) - 1} more scene(s)" if len(found) > 1 else ""
        raise OptionError(
            f"--out {out}", f"holds scenes generated with other settings ({first.name}"
                     f"{others}: {', '.join(diff)}); pass --force to replace them, or "
                     f"choose another --out")
    for scene_dir in found:
        shutil.rmtree(scene_dir)
    return len(found)
