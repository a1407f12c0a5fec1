"""Pure maths and object definitions of the simulator (no pybullet)."""

from __future__ import annotations

import numpy as np
import pytest

from cadon_viz.data import DatasetError
from cadon_viz.geometry import intrinsics_from_fov, look_at, project, transform_points
from cadon_viz.sim import maths, shapes
from cadon_viz.sim.objects import BOOK, CAN, MUG, mesh_set


def _gl(m: list[float]) -> np.ndarray:
    return np.array(m).reshape(4, 4).T  # pybullet matrices are column-major


def test_gl_matrices_reproduce_pinhole_projection():
    rng = np.random.default_rng(0)
    width, height, near, far = 160, 120, 0.05, 3.0
    K = intrinsics_from_fov(width, height, 60.0)
    K[0, 2] += 3.2  # an off-centre principal point must be honoured too
    K[1, 2] -= 1.7
    T = look_at(np.array([0.4, -0.3, 0.5]), np.zeros(3))
    world = rng.uniform(-0.2, 0.2, size=(50, 3))
    cam = transform_points(np.linalg.inv(T), world)
    uv, z = project(cam, K)
    clip = (_gl(maths.gl_projection_matrix(K, width, height, near, far))
            @ _gl(maths.gl_view_matrix(T)) @ np.c_[world, np.ones(len(world))].T).T
    ndc = clip[:, :3] / clip[:, 3:]
    u = (ndc[:, 0] + 1) / 2 * width - 0.5
    v = (1 - ndc[:, 1]) / 2 * height - 0.5  # image row 0 is the top
    np.testing.assert_allclose(np.c_[u, v], uv, atol=1e-9)
    depth = maths.zbuffer_to_depth((ndc[:, 2] + 1) / 2, near, far)
    np.testing.assert_allclose(depth, z, rtol=1e-5)


def test_zbuffer_far_plane_is_no_return():
    assert maths.zbuffer_to_depth(np.array([1.0]), 0.02, 4.0)[0] == 0.0
    assert maths.zbuffer_to_depth(np.array([0.0]), 0.02, 4.0)[0] == pytest.approx(0.02)


@pytest.mark.parametrize("template", [shapes.can_template, shapes.book_template,
                                      lambda: shapes.mug_template()[0]])
def test_templates_fill_the_canonical_cube(template):
    mesh = template()
    np.testing.assert_allclose(mesh.vertices.min(axis=0), -1.0, atol=1e-12)
    np.testing.assert_allclose(mesh.vertices.max(axis=0), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-9)
    assert ((mesh.uvs >= 0) & (mesh.uvs <= 1)).all()
    # outward winding: the signed volume of a closed-ish surface seen from inside is positive
    p = mesh.vertices[mesh.faces]
    volume = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6
    assert volume > 0


def test_keypoints_lie_in_the_canonical_cube():
    for cat in (CAN, BOOK, MUG):
        assert len(cat.keypoints) >= 6
        for name, xyz in cat.keypoints.items():
            assert np.all(np.abs(xyz) <= 1 + 1e-9), (cat.name, name)
    assert {"top_rim_front", "bottom_center"} <= set(CAN.keypoints)
    assert {"top_front_left_corner", "spine_middle"} <= set(BOOK.keypoints)
    assert {"handle_top", "rim_opposite_handle"} <= set(MUG.keypoints)


def test_resting_pose_touches_the_table():
    verts = shapes.book_template().vertices * [0.1, 0.2, 0.02]
    R = maths.rot_x(np.pi / 2)
    T = maths.resting_pose(verts, R, np.array([0.1, 0.2]), 0.625)
    assert transform_points(T, verts)[:, 2].min() == pytest.approx(0.625)


def test_canonical_coordinates_of_a_flat_patch():
    K = intrinsics_from_fov(40, 30, 60.0)
    T_cam = look_at(np.array([0.0, 0.0, 1.0]), np.zeros(3), up=np.array([0.0, 1.0, 0.0]))
    depth = np.ones((30, 40), np.float32)
    ids = np.ones((30, 40), np.int32)
    canon = maths.canonical_coordinates(depth, K, T_cam, ids, {1: (np.eye(4), np.ones(3))})
    np.testing.assert_allclose(canon[..., 2], 0.0, atol=1e-6)  # the z = 0 plane
    assert np.isnan(maths.canonical_coordinates(depth, K, T_cam, ids * 2,
                                                {1: (np.eye(4), np.ones(3))})).all()


def test_mesh_set_errors_name_the_file(tmp_path):
    with pytest.raises(DatasetError, match="does not exist"):
        mesh_set(tmp_path / "nope", tmp_path / "c.yaml")
    bad = tmp_path / "cats.yaml"
    bad.write_text("categories: [unclosed\n")
    with pytest.raises(DatasetError, match="cats.yaml"):
        mesh_set(tmp_path, bad)
    bad.write_text("categories:\n  can: [missing_object]\n")
    with pytest.raises(DatasetError, match="missing_object"):
        mesh_set(tmp_path, bad)
    bad.write_text("objects: 3\n")
    with pytest.raises(DatasetError, match="categories"):
        mesh_set(tmp_path, bad)


def test_canonical_points_match_the_image_and_unknown_bodies_are_background():
    from cadon_viz.sim.truth import FrameTruth

    K = intrinsics_from_fov(40, 30, 60.0)
    T_cam = look_at(np.array([0.0, 0.0, 1.0]), np.zeros(3), up=np.array([0.0, 1.0, 0.0]))
    depth = np.ones((30, 40), np.float32)
    depth[0] = 0  # no return: not lifted
    ids = np.zeros((30, 40), np.int32)
    ids[:, 10:20] = 1
    objects = {1: (np.eye(4), np.full(3, 0.5))}
    rows, cols, values = maths.canonical_points(depth, K, T_cam, ids, objects)
    image = maths.canonical_coordinates(depth, K, T_cam, ids, objects)
    assert len(rows) == 29 * 10 and (rows > 0).all()
    np.testing.assert_allclose(image[rows, cols], values.astype(np.float32))
    assert np.isnan(image[0]).all() and np.isnan(image[:, :10]).all()
    truth = FrameTruth(np.array([0, 0, 7, 0], dtype=np.uint16), {}, {})  # body 1: instance 7
    seg = np.array([[-1, 0, 1, 2, 99, -5]], dtype=np.int32)
    assert truth.instances(seg).tolist() == [[0, 0, 7, 0, 0, 0]]
