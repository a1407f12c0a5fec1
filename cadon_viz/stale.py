"""Temporary files that a killed writer left behind, and their removal on the next run.

Every file is written to a temporary name beside it and renamed into place
(:func:`cadon_viz.data.files.atomic_write_bytes`: ``.<name>.<random>.tmp``); a writer
killed between the two leaves the temporary file. The next run of the same writer
removes those its folder holds from before it started.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

log = logging.getLogger(__name__)

# what atomic_write_bytes names its temporary files
TEMPORARY_PATTERN = ".*.tmp"


def remove_stale_temporaries(folder: Path, pattern: str = TEMPORARY_PATTERN,
                             before: float | None = None) -> list[Path]:
    """Deletes the temporary files in ``folder`` last written before ``before``.

    Args:
        folder: The folder a writer writes into (not searched below it).
        pattern: Glob of the writer's temporary names.
        before: Epoch seconds (default: now); a file written since is another writer's,
            still at work, and is kept.

    Returns:
        The files removed (a folder that does not exist holds none).
    """
    folder = Path(folder)
    if not folder.is_dir():
        return []
    cutoff = time.time() if before is None else before
    removed = []
    for path in folder.glob(pattern):
        try:
            if path.is_file() and path.stat().st_mtime < cutoff:
                path.unlink()
                removed.append(path)
        except FileNotFoundError:
            continue  # its writer renamed or removed it meanwhile
    if removed:
        log.info("removed %d stale temporary file(s) of a killed write in %s",
                 len(removed), folder)
    return removed
