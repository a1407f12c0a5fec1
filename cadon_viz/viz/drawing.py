"""Drawing on ``uint8`` RGB images (OpenCV): alpha blending and a crosshair marker."""

from __future__ import annotations

import numpy as np


def blend(image: np.ndarray, overlay: np.ndarray, alpha: float) -> np.ndarray:
    """``(1 - alpha) * image + alpha * overlay`` for uint8 images."""
    import cv2

    return cv2.addWeighted(
        np.ascontiguousarray(image), 1.0 - alpha, np.ascontiguousarray(overlay), alpha, 0.0
    )


def draw_marker(image: np.ndarray, col: int, row: int, colour=(0, 255, 0)) -> np.ndarray:
    """A copy of ``image`` with a crosshair at pixel ``(col, row)``."""
    import cv2

    out = np.array(image, copy=True)
    size = max(7, image.shape[1] // 40)
    cv2.drawMarker(out, (int(col), int(row)), colour, cv2.MARKER_CROSS, size, 2)
    return out
