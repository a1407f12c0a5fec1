"""Object pixels from depth: the support plane found by RANSAC, what stands above it."""

from __future__ import annotations

import numpy as np

from cadon_viz.data.foreground import back_project, fit_plane, foreground_mask, frame_above_table

K = np.array([[100.0, 0, 39.5], [0, 100.0, 29.5], [0, 0, 1]])


def tilted_table(height=60, width=80):
    """Depth of the plane ``n . x + d = 0`` seen by ``K``, and a box 5 cm above it."""
    n = np.array([0.0, -0.8, -0.6])
    d = 0.9
    v, u = np.mgrid[0:height, 0:width]
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u, float)],
                    axis=-1)
    depth = -d / (rays @ n)
    box = np.zeros((height, width), bool)
    box[20:35, 30:50] = True
    depth_box = -(d - 0.05) / (rays @ n)  # a parallel plane 5 cm nearer the camera
    return np.where(box, depth_box, depth), box


def test_the_table_is_found_and_the_box_stands_above_it():
    depth, box = tilted_table()
    points, _ = back_project(depth, K)
    plane = fit_plane(points, np.random.default_rng(0))
    assert np.allclose(np.abs(plane.normal), [0.0, 0.8, 0.6], atol=1e-3)
    assert plane.height(np.zeros((1, 3)))[0] > 0  # the camera is above the table
    mask = foreground_mask(depth, K)
    assert (mask == box).mean() > 0.99


def test_pixels_without_depth_are_never_foreground():
    depth, box = tilted_table()
    depth[22:25, 32:40] = 0.0
    mask = foreground_mask(depth, K)
    assert not mask[22:25, 32:40].any() and mask[30, 45]


def test_no_plane_leaves_every_pixel_with_depth():
    depth = np.zeros((10, 10))
    depth[0, 0] = depth[5, 5] = 1.0
    assert foreground_mask(depth, K).sum() == 2


def test_a_frames_table_is_read_from_its_own_depth_and_intrinsics():
    from types import SimpleNamespace

    depth, box = tilted_table()
    frame = SimpleNamespace(depth=lambda: depth.astype(np.float32), K=K)
    assert (frame_above_table(frame) == box).mean() > 0.99
