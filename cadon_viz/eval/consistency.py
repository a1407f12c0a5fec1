"""A keypoint benchmark checked against the dataset it is evaluated on.

``keypoints.json`` validates on its own (:mod:`cadon_viz.data.keypoints`), but each
image record names a scene, a frame and a size that only the dataset can confirm.
An image declared 1000x1000 over a 160x120 frame would otherwise pass, and its
keypoints would be scored at the wrong pixels.
"""

from __future__ import annotations

from pathlib import Path

from cadon_viz.data.errors import DatasetError, Problem
from cadon_viz.data.keypoints import ImageRecord, KeypointFile
from cadon_viz.data.scene import Dataset

_SHOWN = 5  # problems spelled out in the one-line message; all are in DatasetError.problems


def image_problem(record: ImageRecord, frames: set[int], width: int, height: int) -> str | None:
    """What is wrong with one image record, given its scene's frames and image size."""
    if record.frame not in frames:
        return f"the scene has no frame {record.frame} ({len(frames)} in its pose_data.yaml)"
    if (record.width, record.height) != (width, height):
        return (f"declares {record.width}x{record.height}, but the dataset's frames are "
                f"{width}x{height}")
    return None


def check_against_dataset(content: KeypointFile, dataset: Dataset, path: Path | str) -> None:
    """Raises unless every image of ``content`` is a frame of ``dataset`` at its true size.

    Args:
        content: A loaded benchmark.
        dataset: The dataset its images come from.
        path: The benchmark file, named in the message.

    Raises:
        DatasetError: naming ``path`` and every image whose scene or frame is unknown or
            whose size differs from the frame's.
    """
    path = Path(path)
    scenes = {s.name: s for s in dataset.scenes}
    problems: list[Problem] = []
    for record in content.images:
        where = f"image {record.id} ({record.scene} frame {record.frame})"
        scene = scenes.get(record.scene)
        if scene is None:
            problems.append(Problem(path, f"{where}: no scene {record.scene!r} in "
                                          f"{dataset.root}"))
            continue
        _, width, height = scene.camera  # DatasetError naming camera_info.yaml
        reason = image_problem(record, set(scene.indices), width, height)
        if reason is not None:
            problems.append(Problem(path, f"{where}: {reason}"))
    if problems:
        shown = "; ".join(p.reason for p in problems[:_SHOWN])
        more = f"; and {len(problems) - _SHOWN} more" if len(problems) > _SHOWN else ""
        raise DatasetError(path, shown + more, problems)
