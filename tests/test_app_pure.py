"""Pure parts of the app: ray -> pixel on image planes, heatmap colouring, layouts,
frustum maths, the one-click match pipeline, the caches and the Rerun export."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from cadon_viz.viz import layouts
from cadon_viz.viz.cache import DescriptorCache, FrameCache, FrameRecord
from cadon_viz.viz.cameras import frustum_corners, frustum_params, matrix_to_wxyz
from cadon_viz.viz.colours import colormap_lut, heat_colours, kernel_lut, label_colours
from cadon_viz.viz.drawing import blend
from cadon_viz.viz.html_pictures import jpeg_base64, picture_html, picture_style
from cadon_viz.viz.image_plane import ImagePlane, ray_to_pixel, ray_to_uv, uv_to_world, wall_pose
from cadon_viz.viz.matching import match_one
from cadon_viz.viz.models import ColourModel, NamedModel, PositionModel


def _random_pose(rng) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    R = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, rng.normal(size=3)
    return T


def test_ray_to_pixel_inverts_uv_to_world_on_random_planes():
    rng = np.random.default_rng(0)
    for _ in range(50):
        plane = ImagePlane(640, 480, float(rng.uniform(0.2, 3.0)), _random_pose(rng))
        u, v = rng.uniform(-0.49, 639.49), rng.uniform(-0.49, 479.49)
        target = uv_to_world(plane, u, v)
        origin = target - plane.T_world_plane[:3, 2] * 2.0 + rng.normal(scale=0.3, size=3)
        uv = ray_to_uv(plane, origin, target - origin)
        assert np.allclose(uv, (u, v), atol=1e-6)
        assert ray_to_pixel(plane, origin, target - origin) == (int(round(u)), int(round(v)))


def test_ray_to_pixel_pixel_edges_and_misses():
    plane = ImagePlane(4, 2, 4.0, wall_pose(0.0, 0.0))  # 1 m per pixel, centred
    eye = np.array([0.0, -5.0, 0.0])
    # Image x runs along world +x; image down is world -z.
    assert ray_to_pixel(plane, eye, np.array([-1.9, 5.0, 0.9])) == (0, 0)
    assert ray_to_pixel(plane, eye, np.array([1.9, 5.0, -0.9])) == (3, 1)
    assert ray_to_pixel(plane, eye, np.array([-1.01, 5.0, 0.0])) == (0, 1)  # pixel 0 ends at -1 m
    assert ray_to_pixel(plane, eye, np.array([2.1, 5.0, 0.0])) is None  # right of the image
    assert ray_to_pixel(plane, eye, np.array([1.0, 0.0, 0.0])) is None  # parallel
    assert ray_to_pixel(plane, eye, np.array([0.0, -1.0, 0.0])) is None  # plane behind


def test_matrix_to_wxyz_round_trips():
    rng = np.random.default_rng(1)
    for _ in range(20):
        T = _random_pose(rng)
        w, x, y, z = matrix_to_wxyz(T[:3, :3])
        R = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ])
        assert np.allclose(R, T[:3, :3], atol=1e-9)


def test_frustum_params_and_corners():
    K = np.array([[100.0, 0, 31.5], [0, 100.0, 23.5], [0, 0, 1]])
    fov, aspect = frustum_params(K, 64, 48)
    assert fov == pytest.approx(2 * np.arctan(24 / 100))
    assert aspect == pytest.approx(64 / 48)
    corners = frustum_corners(K, 64, 48, np.eye(4), depth=2.0)
    assert np.allclose(corners[0], [-32 / 100 * 2, -24 / 100 * 2, 2.0])
    assert np.allclose(corners[4], 0.0)


def test_heat_colours_follow_exp_kernel():
    kernel = 0.2
    d = np.array([[0.0, 0.2, 10.0]], np.float32)
    colours = heat_colours(d, kernel)
    cmap = colormap_lut("inferno")
    for i, heat in enumerate(np.exp(-d[0] / kernel)):
        expected = cmap[int(round(heat * 255))]
        assert np.abs(colours[0, i].astype(int) - expected).max() <= 3
    assert (colours[0, 0] == cmap[-1]).all() and (colours[0, 2] == cmap[0]).all()


def test_heatmap_blends_over_the_image():
    image = np.full((2, 2, 3), 100, np.uint8)
    out = blend(image, heat_colours(np.zeros((2, 2), np.float32), 0.1), 0.5)
    hot = colormap_lut("inferno")[-1].astype(int)
    assert np.abs(out[0, 0].astype(int) - (100 + hot) / 2).max() <= 1
    with pytest.raises(ValueError):
        kernel_lut(0.0)


def test_label_colours_are_distinct_and_stable():
    colours, names = label_colours(["b", "a", "b", "c"])
    assert names == ["a", "b", "c"]
    assert (colours[0] == colours[2]).all() and not (colours[0] == colours[1]).all()


def test_layouts_separate_two_cliques():
    W = np.zeros((6, 6))
    W[:3, :3] = 1.0
    W[3:, 3:] = 1.0
    W[2, 3] = W[3, 2] = 0.01
    for dim in (2, 3):
        pos = layouts.force_layout(W, dim, seed=0)
        assert pos.shape == (6, dim) and np.abs(pos).max() <= 0.5 + 1e-9
        within = np.mean([np.linalg.norm(pos[i] - pos[j]) for i in range(3) for j in range(3)])
        across = np.mean([np.linalg.norm(pos[i] - pos[j]) for i in range(3) for j in range(3, 6)])
        assert across > 2 * within
        assert np.allclose(pos, layouts.force_layout(W, dim, seed=0))  # deterministic
    assert layouts.force_layout(np.zeros((1, 1))).shape == (1, 2)


def test_edge_list_and_grid():
    W = np.array([[0, 0.5, 0.1], [0.5, 0, 0.9], [0.1, 0.9, 0]])
    assert layouts.edge_list(W, threshold=0.2).tolist() == [[1, 2], [0, 1]]
    g = layouts.grid_centres(2, 3, 1.0, 0.5, 0.1)
    assert g.shape == (2, 3, 2) and np.allclose(g[1, 2], [2.2, -0.6])
    pts = layouts.normalise_points(np.array([[0.0, 0.0], [4.0, 2.0]]), size=2.0)
    assert np.allclose(pts, [[-1, -0.5], [1, 0.5]])


def _record(rgb: np.ndarray, depth: float = 1.0) -> FrameRecord:
    h, w = rgb.shape[:2]
    K = np.array([[50.0, 0, (w - 1) / 2], [0, 50.0, (h - 1) / 2], [0, 0, 1]])
    return FrameRecord(("s", 0), rgb, np.full((h, w), depth, np.float32),
                       np.ones((h, w), bool), K, np.eye(4))


def test_match_one_with_known_answer_models():
    rng = np.random.default_rng(2)
    rgb = rng.integers(0, 255, (30, 40, 3), dtype=np.uint8)
    rec = _record(rgb)
    desc = PositionModel().describe(rgb[None])[0]
    res = match_one("position", desc[:, 7, 11], rec, desc, (11, 7), kernel=0.05)
    assert res.uv == (11, 7) and res.distance == pytest.approx(0.0)
    assert np.allclose(res.point_world, [(11 - 19.5) / 50, (7 - 14.5) / 50, 1.0])
    assert res.image.shape == rgb.shape and res.image.dtype == np.uint8
    assert res.heat.shape == rgb.shape and res.heat.dtype == np.uint8  # no heat_desc given
    # Colour model: the match is the pixel of nearest colour.
    src = rng.integers(0, 255, (30, 40, 3), dtype=np.uint8)
    query = ColourModel().describe(src[None])[0][:, 3, 5]
    cdesc = ColourModel().describe(rgb[None])[0]
    res = match_one("colour", query, rec, cdesc, (5, 3), kernel=0.1)
    dist = np.linalg.norm(rgb / 255.0 - src[3, 5] / 255.0, axis=-1)
    row, col = np.unravel_index(np.argmin(dist), dist.shape)
    assert res.uv == (col, row)


def test_descriptor_cache_computes_once(tmp_path):
    from cadon_viz.testing import make_dataset

    ds = make_dataset(tmp_path, n_scenes=1, width=32, height=24, n_frames=2, mesh=False)
    frames = FrameCache(ds)
    cache = DescriptorCache(frames, [NamedModel("p", PositionModel())])
    key = (ds.scenes[0].name, ds.scenes[0].indices[0])
    assert cache.peek(key, "p") is None
    a = cache.get(key, "p")
    b = cache.get(key, "p")
    assert a is b and cache.computed == 1 and isinstance(a, torch.Tensor)
    assert a.shape == (2, 24, 32)


def test_clutter_frames_are_described_by_the_clutter_rule(tmp_path):
    from cadon_viz.data import layout
    from cadon_viz.data.files import atomic_write_yaml
    from cadon_viz.data.scene import Dataset, ObjectInfo, SceneMeta
    from cadon_viz.model.scale import ByFrameKind
    from cadon_viz.testing import make_dataset

    ds = make_dataset(tmp_path, n_scenes=2, width=32, height=24, n_frames=1, mesh=False)
    clutter = ds.scenes[1]
    atomic_write_yaml(layout.scene_meta_path(clutter.path), SceneMeta(
        "multi_object", (ObjectInfo(1, "ball_1", "ball"),), split="test").to_dict())
    ds = Dataset.open(ds.root)
    cache = DescriptorCache(FrameCache(ds), [NamedModel("m", ByFrameKind(
        PositionModel(1.0), PositionModel(5.0)))])
    single = cache.get((ds.scenes[0].name, ds.scenes[0].indices[0]), "m")
    scene = ds.scene(clutter.name)
    multi = cache.get((scene.name, scene.indices[0]), "m")
    assert float(single.max()) < 1.0 < float(multi.max())  # the clutter describer's scale


def test_a_bad_clutter_scale_is_refused_before_loading(tmp_path):
    from cadon_viz.errors import OptionError
    from cadon_viz.viz.commands import build_app

    with pytest.raises(OptionError, match="--clutter-scale"):
        build_app(tmp_path, [], port=0, clutter_scale=0.0)


def test_graph_node_labels(tmp_path):
    from cadon_viz.testing import make_dataset, make_graph
    from cadon_viz.viz.context import AppContext
    from cadon_viz.viz.models import standin_models
    from cadon_viz.viz.panels.graph import node_labels

    ds = make_dataset(tmp_path, n_scenes=4, width=32, height=24, n_frames=3, mesh=False)
    graph = make_graph(ds)
    ctx = AppContext.create(ds, standin_models(), graph=graph)
    assert node_labels(graph, ctx, "category") == ["ball", "orb", "ball", "orb"]
    assert node_labels(graph, ctx, "instance") == ["ball_0", "orb_1", "ball_2", "orb_3"]
    assert len(node_labels(graph, ctx, "class")) == 4


def test_picture_html_layers_target_heatmap_and_marker():
    import base64
    import re

    import cv2

    rows, cols = np.mgrid[0:48, 0:64]
    image = np.stack([cols * 4, rows * 5, np.full_like(rows, 30)], -1).astype(np.uint8)
    heat = np.full((24, 32, 3), (200, 10, 10), np.uint8)

    def decode(data: str) -> np.ndarray:
        back = cv2.imdecode(np.frombuffer(base64.b64decode(data), np.uint8), cv2.IMREAD_COLOR)
        return cv2.cvtColor(back, cv2.COLOR_BGR2RGB)

    base = jpeg_base64(image, quality=95)
    style = picture_style("cm-t0", base)
    data = re.fullmatch(r"<style>\.cm-t0\{background-image:url\(data:image/jpeg;base64,"
                        r"([^)]+)\);background-size:100% 100%\}</style>", style).group(1)
    assert np.abs(decode(data).astype(int) - image).mean() < 3  # RGB order kept
    plain = picture_html("t1 <don> & co", "cm-t0", (64, 48))
    assert "t1 &lt;don&gt; &amp; co" in plain and "<don>" not in plain
    assert 'class="cm-t0"' in plain and "aspect-ratio:64/48" in plain
    assert "<img" not in plain and "<svg" not in plain
    html = picture_html("c", "cm-t0", (64, 48), jpeg_base64(heat), 0.6, (10, 20),
                             (0, 190, 255))
    assert base not in html  # the target is not sent again with a click
    layers = re.findall(r'data-match="(\w+)"[^>]*src="data:image/jpeg;base64,([^"]+)"', html)
    assert [name for name, _ in layers] == ["heat"]
    assert np.abs(decode(layers[0][1]).astype(int) - heat).mean() < 3
    assert "opacity:0.600" in html and 'stroke="rgb(0,190,255)"' in html
    assert 'x1="10.5" y1="17.0" x2="10.5" y2="24.0"' in html  # vertical bar through (10, 20)


def test_pixel_index_finds_the_scans_best_match():
    from cadon_viz.model.query import best_match
    from cadon_viz.viz.cache import pixel_index
    from cadon_viz.viz.matching import nearest_pixel

    gen = torch.Generator().manual_seed(0)
    for dim in (3, 16):
        desc = torch.randn(dim, 24, 32, generator=gen)
        index = pixel_index(desc)
        for _ in range(20):
            query = torch.randn(dim, generator=gen)
            uv, dist = nearest_pixel(index, query, 32)
            want_uv, want_dist = best_match(query, desc)
            assert uv == want_uv  # continuous random descriptors: no ties
            assert dist == pytest.approx(want_dist, rel=1e-5)
        # a pixel's own descriptor finds that pixel
        assert nearest_pixel(index, desc[:, 5, 7], 32) == ((7, 5), 0.0)
