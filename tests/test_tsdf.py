"""TSDF fusion against an analytic sphere rendered exactly by ray casting."""

import numpy as np
import pytest

from cadon_viz.cli import main
from cadon_viz.data import Dataset
from cadon_viz.recon.tsdf import TSDFConfig, fuse, read_ply, reconstruct_scene, simplify
from cadon_viz.testing import write_sphere_scene

RADIUS = 0.1


@pytest.fixture(scope="module")
def sphere_dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("tsdf")
    write_sphere_scene(root / "sphere", n_frames=12, width=160, height=120, radius=RADIUS)
    return root


def test_mesh_lies_on_the_true_surface(sphere_dataset):
    scene = Dataset.open(sphere_dataset).scenes[0]
    mesh = fuse(scene.frames, TSDFConfig(voxel_size=0.004))
    assert mesh.triangles.shape[0] > 1000
    err = np.abs(np.linalg.norm(mesh.vertices, axis=1) - RADIUS)
    assert err.mean() < 0.0015, err.mean()
    assert np.percentile(err, 99) < 0.004, np.percentile(err, 99)
    # The cameras circle above the equator: the whole upper hemisphere is covered.
    directions = mesh.vertices / np.linalg.norm(mesh.vertices, axis=1, keepdims=True)
    upper = directions[directions[:, 2] > 0.2]
    azimuth = np.arctan2(upper[:, 1], upper[:, 0])
    counts, _ = np.histogram(azimuth, bins=12, range=(-np.pi, np.pi))
    assert counts.min() > 20, counts
    # Colours come from the images (the test colours the sphere by its normal).
    np.testing.assert_allclose(mesh.colors[:, 2], directions[:, 2] * 0.5 + 0.5, atol=0.1)


def test_simplified_mesh_keeps_the_surface_and_its_colours(sphere_dataset):
    scene = Dataset.open(sphere_dataset).scenes[0]
    mesh = fuse(scene.frames, TSDFConfig(voxel_size=0.004))
    small = simplify(mesh, 2000)
    assert 1000 < len(small.triangles) <= 2000 < len(mesh.triangles)
    assert small.vertices.shape == small.colors.shape
    assert small.triangles.max() < len(small.vertices)  # no dangling indices
    err = np.abs(np.linalg.norm(small.vertices, axis=1) - RADIUS)
    assert np.percentile(err, 99) < 0.004, np.percentile(err, 99)
    directions = small.vertices / np.linalg.norm(small.vertices, axis=1, keepdims=True)
    np.testing.assert_allclose(small.colors[:, 2], directions[:, 2] * 0.5 + 0.5, atol=0.1)
    assert simplify(small, 10_000) is small  # already small enough
    with pytest.raises(ValueError, match="max_triangles"):
        simplify(mesh, 0)


def test_reconstruct_writes_ply_and_records_it(sphere_dataset):
    scene = Dataset.open(sphere_dataset).scenes[0]
    path = reconstruct_scene(scene)
    again = Dataset.open(sphere_dataset).scenes[0]
    assert again.mesh_path == path and again.meta.mesh == "processed/fusion_mesh.ply"
    assert read_ply(path).vertices.shape[0] > 1000
    assert again.meta.objects == scene.meta.objects  # metadata kept


def test_cli_skips_finished_scenes_unless_forced(sphere_dataset, capsys):
    mesh = sphere_dataset / "sphere" / "processed" / "fusion_mesh.ply"
    if not mesh.exists():
        reconstruct_scene(Dataset.open(sphere_dataset).scenes[0])
    before = mesh.stat().st_mtime_ns
    with pytest.raises(SystemExit) as e:
        main(["reconstruct", str(sphere_dataset)])
    assert e.value.code == 0 and mesh.stat().st_mtime_ns == before
    assert "skipped 1" in capsys.readouterr().out
    with pytest.raises(SystemExit) as e:
        main(["reconstruct", str(sphere_dataset), "--force", "--voxel-size", "0.006"])
    assert e.value.code == 0 and mesh.stat().st_mtime_ns != before
