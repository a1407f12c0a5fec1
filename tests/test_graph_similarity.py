"""Similarity graph maths: W-, W+, W, c by hand; batched assignment vs scipy; K-means; I/O."""

from __future__ import annotations

import dataclasses
import zipfile

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.optimize import linear_sum_assignment

from cadon_viz.graph.assignment import batched_min_assignment, permutations
from cadon_viz.graph.kmeans import global_kmeans, local_kmeans
from cadon_viz.graph.similarity import (
    GraphConfig,
    SimilarityGraph,
    build_similarity_graph,
    combine,
    confidence,
    feature_scale,
    histograms,
    w_minus,
    w_plus,
)
from cadon_viz.graph.store import GraphFileError

SQ5 = np.sqrt(5.0)

# node 0: (0,0), (1,0); node 1: (1,1), (0,1); node 2: (3,0) only (padded with a zero row)
CENTROIDS = np.array(
    [[[0, 0], [1, 0]], [[1, 1], [0, 1]], [[3, 0], [0, 0]]], dtype=np.float32
)
COUNTS = np.array([2, 2, 1])
# best matchings: 0-1 pairs (0,0)-(0,1) and (1,0)-(1,1): sum 2 over 2 pairs, 2 dims -> 0.5;
# 0-2: (1,0)-(3,0) = 2 over 1 pair, 2 dims -> 1; 1-2: (1,1)-(3,0) = sqrt 5 -> sqrt(5) / 2
W_MINUS = np.array([[0, 0.5, 1.0], [0.5, 0, SQ5 / 2], [1.0, SQ5 / 2, 0]])


def test_w_minus_by_hand():
    np.testing.assert_allclose(w_minus(CENTROIDS, COUNTS), W_MINUS, atol=1e-6)


def test_w_plus_by_hand():
    hist = np.array([[2, 2, 0], [0, 1, 1], [4, 0, 0]])
    count = w_plus(hist)  # the default: frame pairs sharing a global cluster
    assert count[0, 1] == 2 and count[0, 2] == 8 and count[1, 2] == 0
    co = w_plus(hist, "cooccurrence")
    assert co[0, 1] == pytest.approx(0.25) and co[0, 2] == pytest.approx(0.5) and co[1, 2] == 0
    inter = w_plus(hist, "intersection")
    assert inter[0, 1] == pytest.approx(0.5) and inter[0, 2] == pytest.approx(0.5)
    assert inter[1, 2] == 0 and np.allclose(np.diag(inter), 1)
    with pytest.raises(ValueError, match="unknown W"):
        w_plus(hist, "nope")


def test_w_plus_counts_the_frame_pairs_sharing_a_cluster():
    rng = np.random.default_rng(0)
    seq = rng.integers(0, 4, 60)
    seq[:4] = np.arange(4)
    clusters = rng.integers(0, 5, 60)
    hist = histograms(seq, clusters, 4, 5)
    count, fraction = w_plus(hist, "count"), w_plus(hist, "cooccurrence")
    for i in range(4):
        for j in range(4):
            if i == j:
                continue
            pairs = sum(  # a direct loop over every (frame of i, frame of j) pair
                1 for f in range(60) for g in range(60)
                if seq[f] == i and seq[g] == j and clusters[f] == clusters[g]
            )
            assert count[i, j] == pairs
            n_i, n_j = (seq == i).sum(), (seq == j).sum()
            assert fraction[i, j] == pytest.approx(pairs / (n_i * n_j))


def test_w_and_confidence_by_hand():
    wp = np.array([[1, 0.25, 0.5], [0.25, 1, 0], [0.5, 0, 1]])
    wm = np.array([[0, 0.01, 0.2], [0.01, 0, 0.3], [0.2, 0.3, 0]])
    w = combine(wp, wm, lam=0.1)
    np.testing.assert_allclose(w, [[0, 0.015, 0], [0.015, 0, 0], [0, 0, 0]], atol=1e-12)
    c = confidence(wm)
    np.testing.assert_allclose(c, [[0, 0, 0.19 / 0.29], [0, 0, 1], [0.19 / 0.29, 1, 0]])
    assert confidence(np.zeros((1, 1))).tolist() == [[0.0]]
    assert confidence(np.array([[0, 0.3], [0.3, 0]])).tolist() == [[0, 1], [1, 0]]


def test_build_end_to_end_by_hand():
    # sequences with <= n_local frames keep their frames as centroids: W- is CENTROIDS' W-
    features = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [3, 0]], dtype=np.float32)
    seq = np.array([0, 0, 1, 1, 2])
    cfg = GraphConfig(n_local=2, n_global=2, scale="none", lam=1.0)
    g = build_similarity_graph(features, seq, names=["a", "b", "c"], config=cfg)
    np.testing.assert_allclose(g.W_minus, W_MINUS, atol=1e-6)
    assert g.local_counts.tolist() == [2, 2, 1] and g.feature_scale == 1.0
    assert g.global_histograms.sum(1).tolist() == [2, 2, 1]
    np.testing.assert_allclose(g.W, combine(g.W_plus, g.W_minus, 1.0))
    np.testing.assert_allclose(g.confidence, confidence(g.W_minus))
    rms = build_similarity_graph(features, seq, config=dataclasses.replace(cfg, scale="rms"))
    assert rms.feature_scale == pytest.approx(feature_scale(features))
    np.testing.assert_allclose(rms.W_minus, W_MINUS * rms.feature_scale, atol=1e-6)
    with pytest.raises(ValueError, match="at least one frame"):
        build_similarity_graph(features, np.array([0, 0, 2, 2, 2]))


def planted_frames(n_seq=30, frames=(3, 40), k_true=4, dim=16, seed=0):
    rng = np.random.default_rng(seed)
    cls = rng.integers(0, k_true, n_seq)
    centres = rng.normal(size=(k_true, dim)) * 5
    sizes = rng.integers(frames[0], frames[1], n_seq)
    feats = np.concatenate([centres[c] + rng.normal(size=(s, dim)) * 0.3
                            for c, s in zip(cls, sizes, strict=True)])
    return feats.astype(np.float32), np.repeat(np.arange(n_seq), sizes), cls


def test_build_is_deterministic():
    feats, seq, _ = planted_frames()
    cfg = GraphConfig(n_global=20)
    a, b = (build_similarity_graph(feats, seq, config=cfg) for _ in range(2))
    for key in ("W", "W_minus", "W_plus", "local_centroids", "frame_clusters"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))


def test_local_kmeans_recovers_planted_clusters():
    rng = np.random.default_rng(1)
    offsets = np.array([[0, 0], [10, 0], [0, 10], [10, 10], [20, 20]], np.float32)
    feats, seq = [], []
    for i, size in enumerate([50, 200, 3, 5, 120]):
        pts = offsets[np.arange(size) % 5] + rng.normal(size=(size, 2)) * 0.1 + 100 * i
        feats.append(pts)
        seq += [i] * size
    feats = np.concatenate(feats).astype(np.float32)
    cents, counts = local_kmeans(feats, np.array(seq), 5, k=5, seed=0, chunk_elems=600)
    assert counts.tolist() == [5, 5, 3, 5, 5]
    for i in (0, 1, 4):
        got = np.sort(cents[i] - 100 * i, axis=0)
        np.testing.assert_allclose(got, np.sort(offsets, axis=0), atol=0.1)
    np.testing.assert_array_equal(cents[2, :3], feats[seq.index(2) : seq.index(2) + 3])
    assert (cents[2, 3:] == 0).all()


def test_global_kmeans_recovers_planted_clusters():
    from sklearn.metrics import adjusted_rand_score

    feats, _, _ = planted_frames(n_seq=60)
    rng = np.random.default_rng(0)
    truth = rng.integers(0, 12, len(feats))
    centres = rng.normal(size=(12, 16)) * 10
    x = (centres[truth] + rng.normal(size=(len(feats), 16))).astype(np.float32)
    cents, labels = global_kmeans(x, 12, seed=0, sample_factor=8, full_iters=3, chunk=100)
    assert cents.shape == (12, 16) and adjusted_rand_score(truth, labels) > 0.99
    d = ((x[:, None] - cents[None]) ** 2).sum(-1)
    np.testing.assert_array_equal(labels, d.argmin(1))  # labels are the nearest final centre
    assert global_kmeans(x[:5], 300)[0].shape == (5, 16)  # capped by the number of frames


def _scipy_min(cost, rows, cols):
    sub = cost[:rows, :cols]
    r, c = linear_sum_assignment(sub)
    return sub[r, c].sum()


@settings(max_examples=200, deadline=None)
@given(
    k=st.integers(1, 6),
    data=st.data(),
)
def test_batched_assignment_matches_scipy(k, data):
    p = data.draw(st.integers(1, 6))
    cost = data.draw(arrays(np.float64, (p, k, k), elements=st.floats(0, 100, width=32)))
    integer = data.draw(st.booleans())
    if integer:
        cost = np.round(cost)  # many ties
    rows = data.draw(arrays(np.int64, p, elements=st.integers(1, k)))
    cols = data.draw(arrays(np.int64, p, elements=st.integers(1, k)))
    value, match = batched_min_assignment(cost, rows, cols)
    for i in range(p):
        assert value[i] == pytest.approx(_scipy_min(cost[i], rows[i], cols[i]), rel=1e-12)
        real = match[i][match[i] >= 0]
        assert len(real) == min(rows[i], cols[i]) and len(set(real)) == len(real)
        assert (real < cols[i]).all() and (match[i, rows[i]:] == -1).all()
        used = np.flatnonzero(match[i] >= 0)
        assert cost[i, used, match[i, used]].sum() == value[i]


def test_batched_assignment_many_random_problems_exactly():
    rng = np.random.default_rng(0)
    cost = rng.random((3000, 5, 5))
    rows, cols = rng.integers(1, 6, 3000), rng.integers(1, 6, 3000)
    value, _ = batched_min_assignment(cost, rows, cols, chunk=700)
    expected = [_scipy_min(c, r, q) for c, r, q in zip(cost, rows, cols, strict=True)]
    np.testing.assert_array_equal(value, expected)
    assert permutations(5).shape == (120, 5)
    big = rng.random((20, 7, 7))  # beyond enumeration: scipy one by one, same answers
    value7, match7 = batched_min_assignment(big, np.full(20, 7), np.full(20, 4))
    np.testing.assert_array_equal(value7, [_scipy_min(c, 7, 4) for c in big])
    assert ((match7 >= 0).sum(1) == 4).all()
    with pytest.raises(ValueError, match="rows and cols"):
        batched_min_assignment(np.zeros((1, 3, 3)), [0], [3])


def small_graph() -> SimilarityGraph:
    feats, seq, cls = planted_frames(n_seq=8)
    labels = [f"c{c}" for c in cls]
    labels[3] = None
    g = build_similarity_graph(feats, seq, [f"s{i}" for i in range(8)], labels, config=GraphConfig(
        n_global=6, lam=0.5), featuriser="raw")
    return dataclasses.replace(g, classes=np.arange(8) % 2, classes_method="louvain")


def test_save_load_round_trip(tmp_path):
    g = small_graph()
    path = tmp_path / "sub" / "graph.npz"
    g.save(path)
    g.save(path)  # overwrite in place
    assert [p.name for p in path.parent.iterdir()] == ["graph.npz"]  # no temp file left
    h = SimilarityGraph.load(path)
    for f in dataclasses.fields(SimilarityGraph):
        a, b = getattr(g, f.name), getattr(h, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
            assert a.dtype == b.dtype
        else:
            assert a == b, f.name
    assert h.labels[3] is None and h.objects is None


def test_failed_save_keeps_old_file(tmp_path, monkeypatch):
    g = small_graph()
    path = tmp_path / "graph.npz"
    g.save(path)
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", boom)
    with pytest.raises(OSError, match="disk full"):
        g.save(path)
    assert path.read_bytes() == before and len(list(tmp_path.iterdir())) == 1


def test_load_bad_files(tmp_path):
    with pytest.raises(GraphFileError, match="does not exist"):
        SimilarityGraph.load(tmp_path / "none.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(GraphFileError, match="junk.npz: not a readable"):
        SimilarityGraph.load(junk)
    g = small_graph()
    good = tmp_path / "good.npz"
    g.save(good)
    with np.load(good) as z:
        data = {k: z[k] for k in z.files}

    def write(name, **changes):
        d = {**data, **changes}
        for key in [k for k, v in changes.items() if v is None]:
            d.pop(key)
        with zipfile.ZipFile(tmp_path / name, "w"):
            pass
        np.savez(tmp_path / name, **d)
        return tmp_path / name

    with pytest.raises(GraphFileError, match=r"missing.npz: missing key\(s\) W_minus"):
        SimilarityGraph.load(write("missing.npz", W_minus=None))
    with pytest.raises(GraphFileError, match=r"shape.npz: W has shape \(7, 8\)"):
        SimilarityGraph.load(write("shape.npz", W=np.zeros((7, 8))))
    with pytest.raises(GraphFileError, match="hist.npz: global_histograms"):
        SimilarityGraph.load(write("hist.npz", global_histograms=np.zeros((8, 5))))
    with pytest.raises(GraphFileError, match="version.npz: format version 99"):
        SimilarityGraph.load(write("version.npz", format_version=np.array(99)))
    with pytest.raises(GraphFileError, match="config.npz: bad config"):
        SimilarityGraph.load(write("config.npz", config=np.array('{"bogus": 1}')))
