"""``cadon-viz check``."""

from __future__ import annotations

from pathlib import Path

import tyro


def check(dataset: tyro.conf.Positional[Path], quiet: bool = False) -> int:
    """Walks a dataset and reports every problem with its file; exit status 1 if any.

    Args:
        dataset: Dataset folder (or one scene folder) in the Dense Object Nets layout.
        quiet: Print only the problems, no progress bar or summary.
    """
    from cadon_viz.data.check import check_dataset

    problems = check_dataset(dataset, progress=not quiet)
    for p in problems:
        print(f"ERROR {p}")
    if not quiet:
        print(f"{len(problems)} problem(s) in {dataset}" if problems else f"{dataset}: OK")
    return 1 if problems else 0
