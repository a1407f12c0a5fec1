"""``cadon-viz graph`` on a tiny written dataset of coloured blobs, and the featurisers."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from cadon_viz.cli import main
from cadon_viz.data import Dataset, ObjectInfo, SceneMeta, SceneWriter
from cadon_viz.graph.features import (
    FeaturiserConfig,
    FeaturiserError,
    crop_object,
    featurise_sequences,
    make_featuriser,
    register_featuriser,
    training_sequences,
)
from cadon_viz.graph.store import SimilarityGraph

COLOURS = {"red": (220, 30, 30), "green": (30, 200, 40), "blue": (40, 50, 230)}
SHAPES = {"red": "disc", "green": "square", "blue": "disc"}


def write_blob_scene(root: Path, name: str, category: str, n_frames: int, seed: int) -> None:
    """A single-object sequence: a blob of the category's colour and shape, moving around."""
    rng = np.random.default_rng(seed)
    width, height = 48, 40
    K = np.array([[40.0, 0, width / 2], [0, 40.0, height / 2], [0, 0, 1]])
    meta = SceneMeta(objects=(ObjectInfo(1, f"{category}_{seed}", category),))
    writer = SceneWriter(root / name, K, width, height, meta)
    yy, xx = np.mgrid[:height, :width]
    tint = rng.integers(-20, 20, 3)
    for i in range(n_frames):
        cy, cx = rng.integers(12, height - 12), rng.integers(12, width - 12)
        r = rng.integers(6, 10)
        if SHAPES[category] == "disc":
            mask = (yy - cy) ** 2 + (xx - cx) ** 2 <= r * r
        else:
            mask = (abs(yy - cy) <= r) & (abs(xx - cx) <= r)
        rgb = np.full((height, width, 3), 100, np.uint8)
        colour = np.clip(np.array(COLOURS[category]) + tint, 0, 255).astype(np.uint8)
        rgb[mask] = colour
        depth = np.where(mask, 0.5, 1.0).astype(np.float32)
        writer.write_frame(i, rgb, depth, mask, np.eye(4))


@pytest.fixture(scope="module")
def blobs(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("blobs")
    seed = 0
    for category in COLOURS:
        for j in range(4):
            write_blob_scene(root, f"{category}_{j}", category, 6, seed)
            seed += 1
    # a multi-object scene is not a training sequence
    K = np.eye(3)
    meta = SceneMeta(kind="multi_object", objects=(ObjectInfo(1, "x", "red"),))
    w = SceneWriter(root / "zz_clutter", K, 8, 8, meta)
    w.write_frame(0, np.zeros((8, 8, 3), np.uint8), np.ones((8, 8), np.float32),
                  np.zeros((8, 8), bool), np.eye(4))
    return root


def test_crop_object_masks_and_squares():
    rgb = np.full((20, 30, 3), 255, np.uint8)
    mask = np.zeros((20, 30), bool)
    mask[5:9, 10:18] = True  # 4 x 8 box
    crop = crop_object(rgb, mask, pad=0.0)
    assert crop.shape == (8, 8, 3)
    assert crop.sum(-1).astype(bool).sum() == 4 * 8  # only the masked pixels survive
    edge = np.zeros((20, 30), bool)
    edge[0:4, 0:4] = True  # square window sticks out of the image: zero padded
    assert crop_object(rgb, edge, pad=1.0).shape == (8, 8, 3)
    assert crop_object(rgb, np.zeros((20, 30), bool)).shape[0] >= 30  # empty: whole image


def test_featurisers_registry(blobs):
    scenes = training_sequences(Dataset.open(blobs).scenes)
    assert len(scenes) == 12 and all(s.meta.kind == "single_object" for s in scenes)
    raw = featurise_sequences(scenes[:2], make_featuriser("raw"), batch_size=4)
    assert raw.features.shape == (12, 3 * 32 * 32) and raw.features.dtype == np.float32
    assert raw.labels == ("blue", "blue") and raw.sequence.tolist() == [0] * 6 + [1] * 6
    cfg = FeaturiserConfig(seed=3, crop_size=32)
    a = make_featuriser("resnet50-random", cfg)
    b = make_featuriser("resnet50-random", cfg)
    frames = scenes[0].frames[:2]
    rgbs, masks = [f.rgb() for f in frames], [f.mask() for f in frames]
    fa = a(rgbs, masks)
    assert fa.shape == (2, 2048) and np.isfinite(fa).all()
    np.testing.assert_array_equal(fa, b(rgbs, masks))  # seeded
    with pytest.raises(FeaturiserError, match="unknown featuriser"):
        make_featuriser("nope")
    with pytest.raises(FeaturiserError, match="does not exist"):
        make_featuriser("resnet50-imagenet", FeaturiserConfig(weights=blobs / "missing.pth"))
    register_featuriser("test-lazy", "cadon_viz.graph.features:_make_raw")
    assert make_featuriser("test-lazy").dim == 3072


def test_cli_graph(blobs, tmp_path, capsys):
    out = tmp_path / "g" / "graph.npz"
    args = [str(blobs), "--out", str(out), "--featuriser", "raw", "--n-global", "6",
            "--lam", "0.05", "--n-local", "3", "--walk-p", "0.25", "--negative-power", "2",
            "--discover", "louvain", "--quiet"]
    with pytest.raises(SystemExit) as e:
        main(["graph", *args])
    assert e.value.code == 0
    text = capsys.readouterr().out
    assert "12 sequences, 72 frames" in text
    g = SimilarityGraph.load(out)
    assert len(g) == 12 and g.featuriser == "raw" and g.classes is not None
    assert set(g.labels) == set(COLOURS)
    assert g.names[0] == "blue_0"
    assert "louvain:" in text and "accuracy" in text
    # every option reaches the graph's recorded config
    assert (g.config.lam, g.config.n_local, g.config.n_global) == (0.05, 3, 6)
    assert (g.config.walk_p, g.config.negative_power, g.config.w_plus) == (0.25, 2.0, "count")
    # the last line is JSON with the diagnostics, and the file stores the same figures
    last = json.loads(text.strip().splitlines()[-1])
    for key in ("edge_precision", "negative_other_category", "positive_same_category",
                "class_purity", "classes_found", "edges"):
        assert key in last and last[key] == g.diagnostics[key]


def test_cli_graph_reads_the_training_split_only(blobs, tmp_path, capsys):
    data = tmp_path / "data"
    shutil.copytree(blobs, data)
    meta = data / "red_3" / "scene.yaml"
    meta.write_text(meta.read_text() + "split: test\n")
    for extra, nodes in (([], 11), (["--include-test"], 12)):
        out = tmp_path / f"g{nodes}.npz"
        args = ["graph", str(data), "--out", str(out), "--featuriser", "raw", "--n-global",
                "6", "--quiet", *extra]
        with pytest.raises(SystemExit) as e:
            main(args)
        assert e.value.code == 0
        names = SimilarityGraph.load(out).names
        assert len(names) == nodes and ("red_3" in names) == bool(extra)
    capsys.readouterr()


@pytest.mark.parametrize("option", [["--n-global", "0"], ["--n-local", "-1"],
                                    ["--walk-p", "2"], ["--lam", "-1"]])
def test_cli_graph_refuses_bad_options(blobs, tmp_path, capsys, option):
    out = tmp_path / "g.npz"
    with pytest.raises(SystemExit) as e:
        main(["graph", str(blobs), "--out", str(out), "--quiet", *option])
    assert e.value.code == 1
    assert "ERROR bad graph option" in capsys.readouterr().out and not out.exists()


def test_cli_graph_errors(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["graph", str(tmp_path / "nowhere"), "--out", str(tmp_path / "g.npz")])
    assert e.value.code == 1
    assert "dataset folder does not exist" in capsys.readouterr().out

