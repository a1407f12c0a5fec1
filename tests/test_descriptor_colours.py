"""Descriptor colours: the projection's maths, fitted once per model and reused across
frames and restarts, and per-vertex colours of a mesh from the frames that see it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from cadon_viz.data.scene import Dataset
from cadon_viz.testing import write_sphere_scene
from cadon_viz.viz import projections
from cadon_viz.viz.cache import DescriptorCache, FrameCache
from cadon_viz.viz.descriptor_colours import (
    apply_projection,
    fit_projection,
    load_projection,
    project,
    robust_range,
    save_projection,
)
from cadon_viz.viz.models import NamedModel
from cadon_viz.viz.projections import ProjectionStore, projection_path

MIX = np.random.default_rng(3).normal(size=(5, 3)).astype(np.float32)


class LinearColourModel:
    """Descriptor = a fixed linear map of the pixel's RGB to D = 5: equal colours give
    equal descriptors, in any frame."""

    meta: dict = {}

    def __init__(self) -> None:
        self.calls = 0

    def describe(self, images: np.ndarray) -> torch.Tensor:
        self.calls += 1
        x = torch.from_numpy(np.array(images, np.float32) / 255.0)  # (B, H, W, 3)
        return torch.einsum("bhwc,dc->bdhw", x, torch.from_numpy(MIX)).contiguous()


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Dataset:
    root = tmp_path_factory.mktemp("colours") / "ds"
    for i in range(2):
        write_sphere_scene(root / f"seq_{i}", n_frames=4, width=64, height=48,
                           radius=0.1 + 0.02 * i, floor_z=-0.12)
    return Dataset.open(root)


def _checkpoint(tmp_path: Path, content: bytes = b"weights") -> Path:
    stem = tmp_path / "ckpt" / "model"
    stem.parent.mkdir(parents=True, exist_ok=True)
    stem.with_name("model.safetensors").write_bytes(content)
    return stem


# --------------------------------------------------------------------------- pure maths


def test_pca_projection_is_orthonormal_and_spans_the_robust_range():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(4000, 6)) * np.array([5.0, 3.0, 1.0, 0.1, 0.1, 0.1])
    proj = fit_projection(x)
    assert proj.dim == 6
    np.testing.assert_allclose(proj.components @ proj.components.T, np.eye(3), atol=1e-9)
    # the three widest axes, each with its largest entry positive
    np.testing.assert_allclose(np.abs(proj.components[:, :3]), np.eye(3), atol=0.05)
    assert (proj.components[np.arange(3), np.arange(3)] > 0).all()
    y = (x - proj.mean) @ proj.components.T
    lo, hi = robust_range(y)
    np.testing.assert_allclose(proj.low, lo)
    np.testing.assert_allclose(proj.high, hi)
    rgb = apply_projection(proj, torch.from_numpy(x.T.reshape(6, 40, 100).copy()))
    assert rgb.shape == (40, 100, 3) and rgb.dtype == np.uint8
    clipped = ((rgb == 0) | (rgb == 255)).mean(axis=(0, 1))
    assert (clipped > 0.01).all() and (clipped < 0.04).all()  # 1% below, 1% above


def test_three_or_fewer_channels_are_shown_as_they_are():
    rng = np.random.default_rng(1)
    x = rng.uniform(size=(1000, 3))
    proj = fit_projection(x)
    np.testing.assert_array_equal(proj.components, np.eye(3))
    np.testing.assert_array_equal(proj.mean, np.zeros(3))
    two = fit_projection(x[:, :2])
    out = project(two, np.ones((2, 4, 4), np.float32) * 0.5)
    np.testing.assert_allclose(out[..., 2], 0.5)  # the missing channel: constant mid grey


def test_masked_view_greys_the_background_and_bad_samples_are_refused():
    proj = fit_projection(np.random.default_rng(2).normal(size=(100, 4)))
    desc = np.random.default_rng(3).normal(size=(4, 5, 6)).astype(np.float32)
    mask = np.zeros((5, 6), bool)
    mask[1:3, 2:4] = True
    full, masked = apply_projection(proj, desc), apply_projection(proj, desc, mask)
    np.testing.assert_array_equal(masked[mask], full[mask])
    assert (masked[~mask] == 48).all()
    with pytest.raises(ValueError, match="expected"):
        project(proj, desc[:3])
    with pytest.raises(ValueError, match="finite"):
        fit_projection(np.full((10, 4), np.nan))


def test_saved_projection_reads_back_identically(tmp_path):
    proj = fit_projection(np.random.default_rng(4).normal(size=(500, 7)), {"model": "m"})
    path = tmp_path / "m.projection.json"
    save_projection(path, proj)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.projection.json"]  # no temp left
    back = load_projection(path)
    for name in ("mean", "components", "low", "high"):
        np.testing.assert_array_equal(getattr(back, name), getattr(proj, name))
    assert back.info == {"model": "m"}
    path.write_text("{")
    with pytest.raises(ValueError, match="not JSON"):
        load_projection(path)


# --------------------------------------------------------------------------- once, reused


class LiftedPositionModel:
    """Descriptor = a fixed linear map of the pixel's position to D = 5: pixel (u, v) has
    the same descriptor in every frame of the same size."""

    meta: dict = {}

    def describe(self, images: np.ndarray) -> torch.Tensor:
        b, h, w = np.asarray(images).shape[:3]
        v, u = np.mgrid[0:h, 0:w].astype(np.float32)
        x = np.stack([u / w, v / h, np.ones_like(u)])  # (3, H, W)
        d = np.einsum("dc,chw->dhw", MIX, x)
        return torch.from_numpy(np.broadcast_to(d, (b, *d.shape)).copy())


def test_projection_is_fitted_once_and_reused_across_frames(dataset):
    cache = DescriptorCache(FrameCache(dataset), [NamedModel("pos", LiftedPositionModel())])
    keys = [("seq_0", 0), ("seq_0", 2), ("seq_1", 3)]
    shown = {k: cache.colours(k, "pos") for k in keys}
    cache.warm([*keys, ("seq_1", 1)])
    assert cache.projections.fits == {"pos": 1}
    # the same descriptor gets the same colour in another frame and in another scene,
    # however different the pictures are
    for key in keys[1:]:
        np.testing.assert_array_equal(shown[key], shown[keys[0]])
        assert not np.array_equal(cache.frames.get(key).rgb, cache.frames.get(keys[0]).rgb)
    assert len(np.unique(shown[keys[0]].reshape(-1, 3), axis=0)) > 100  # not one flat colour
    # and it is one projection: applying the stored one to any frame gives its colours
    proj = cache.projections.peek("pos")
    for key in keys:
        np.testing.assert_array_equal(shown[key], apply_projection(proj, cache.get(key, "pos")))


def test_stored_projection_is_read_not_refitted_on_restart(dataset, tmp_path, monkeypatch):
    stem = _checkpoint(tmp_path)
    first = ProjectionStore(dataset, [NamedModel("m", LinearColourModel(), path=stem)])
    proj = first.get("m")
    assert first.fits == {"m": 1} and first.loads == {"m": 0}
    path = projection_path(stem)
    assert path == tmp_path / "ckpt" / "model.projection.json" and path.is_file()
    record = json.loads(path.read_text())
    assert record["info"]["weights_sha256"] == projections.weights_hash(stem)
    assert record["info"]["frames"] == 8 and record["low"] and record["high"]

    def no_fit(*args, **kwargs):
        raise AssertionError("refitted although the stored projection fits these weights")

    monkeypatch.setattr(projections, "fit_on_frames", no_fit)
    model = LinearColourModel()
    second = ProjectionStore(dataset, [NamedModel("m", model, path=stem)])  # a restart
    again = second.get("m")
    assert second.loads == {"m": 1} and second.fits == {"m": 0} and model.calls == 0
    np.testing.assert_array_equal(again.components, proj.components)
    desc = LinearColourModel().describe(dataset.scene("seq_1").frame(1).rgb()[None])[0]
    np.testing.assert_array_equal(apply_projection(again, desc), apply_projection(proj, desc))


def test_other_weights_or_a_broken_file_are_fitted_again(dataset, tmp_path, capsys):
    stem = _checkpoint(tmp_path)
    ProjectionStore(dataset, [NamedModel("m", LinearColourModel(), path=stem)]).get("m")
    stem.with_name("model.safetensors").write_bytes(b"retrained")
    store = ProjectionStore(dataset, [NamedModel("m", LinearColourModel(), path=stem)])
    store.get("m")
    assert store.fits == {"m": 1} and "other weights" in capsys.readouterr().out
    projection_path(stem).write_text("[1, 2")
    store = ProjectionStore(dataset, [NamedModel("m", LinearColourModel(), path=stem)])
    store.get("m")
    assert store.fits == {"m": 1} and "fitting it again" in capsys.readouterr().out
    assert load_projection(projection_path(stem)).dim == 5  # rewritten whole


def test_fits_on_the_training_set_its_card_names(dataset, tmp_path):
    class Carded(LinearColourModel):
        meta = {"data": str(dataset.root)}

    other = tmp_path / "other"
    write_sphere_scene(other / "seq_x", n_frames=2, width=32, height=24)
    store = ProjectionStore(Dataset.open(other), [NamedModel("m", Carded())])
    assert store.get("m").info["dataset"] == str(dataset.root)
    missing = ProjectionStore(Dataset.open(other), [NamedModel("m", LinearColourModel())])
    assert missing.get("m").info["dataset"] == str(other)


# --------------------------------------------------------------------------- on the mesh


def _looking_down(height: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    K = np.array([[50.0, 0, 32], [0, 50.0, 24], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # camera z (forward) is world -z
    T[2, 3] = height
    return K, T


def test_vertices_take_the_colour_where_each_frame_sees_them_averaged():
    from cadon_viz.recon.vertex_colours import UNSEEN, View, fuse_vertex_colours

    K, T = _looking_down()
    depth = np.ones((48, 64), np.float32)  # the floor z = 0, one metre below the camera
    ramp = np.zeros((48, 64, 3), np.uint8)
    ramp[..., 0] = np.arange(64)[None, :] * 4
    ramp[..., 1] = np.arange(48)[:, None] * 5
    grey = np.full((48, 64, 3), 200, np.uint8)
    on_floor = np.array([[0.0, 0.0, 0.0], [0.2, 0.1, 0.0], [-0.3, -0.2, 0.0]])
    hidden = np.array([[0.0, 0.0, -0.1]])  # under the floor: the depth test rejects it
    outside = np.array([[5.0, 0.0, 0.0]])  # outside the image
    verts = np.concatenate([on_floor, hidden, outside])
    colours, votes = fuse_vertex_colours(verts, [View(ramp, depth, K, T),
                                                 View(grey, depth, K, T)])
    np.testing.assert_array_equal(votes, [2, 2, 2, 0, 0])
    for p, c in zip(on_floor, colours[:3], strict=True):
        u, v = int(50 * p[0] + 32), int(-50 * p[1] + 24)  # world y points up the image
        np.testing.assert_allclose(c, (ramp[v, u] / 255.0 + 200 / 255.0) / 2)
    np.testing.assert_allclose(colours[3:], UNSEEN)


def test_the_app_colours_a_scene_mesh_by_descriptors(dataset):
    from cadon_viz.recon.tsdf import TSDFConfig, fuse

    scene = dataset.scene("seq_0")
    mesh = fuse(scene.frames, TSDFConfig(voxel_size=0.01))
    cache = DescriptorCache(FrameCache(dataset), [NamedModel("lin", LinearColourModel())])
    colours = cache.mesh_colours("seq_0", "lin", mesh.vertices)
    assert colours.shape == mesh.vertices.shape
    seen = ~np.isclose(colours, 0.5).all(axis=1)
    assert seen.mean() > 0.8
    assert cache.mesh_colours("seq_0", "lin", mesh.vertices) is colours  # kept
    assert cache.projections.fits == {"lin": 1}


def test_rerun_log_holds_descriptor_colours_of_frames_and_meshes(dataset, tmp_path):
    from collections import defaultdict

    from rerun.chunk import RrdReader

    from cadon_viz.recon.tsdf import Mesh
    from cadon_viz.viz.rerun_export import RerunLog

    cache = DescriptorCache(FrameCache(dataset), [NamedModel("lin", LinearColourModel())])
    log = RerunLog(tmp_path / "app.rrd")
    key = ("seq_0", 1)
    log.log_descriptor_colours(key, "lin", cache.colours(key, "lin"))
    log.log_descriptor_colours(key, "lin", cache.colours(key, "lin"))  # once is enough
    mesh = Mesh(np.eye(3), np.array([[0, 1, 2]]), np.full((3, 3), 0.5))
    log.log_mesh_colours("seq_0", "lin", mesh, np.full((3, 3), 0.25))
    log.close()
    components: dict[str, set[str]] = defaultdict(set)
    rows: dict[str, int] = defaultdict(int)
    for chunk in RrdReader(tmp_path / "app.rrd").stream():
        components[chunk.entity_path].update(chunk.to_record_batch().schema.names)
        rows[chunk.entity_path] += chunk.to_record_batch().num_rows
    assert "Image:buffer" in components["/scenes/seq_0/camera/descriptors/lin"]
    assert rows["/scenes/seq_0/camera/descriptors/lin"] == 1
    assert "Mesh3D:vertex_colors" in components["/scenes/seq_0/mesh_descriptors/lin"]
