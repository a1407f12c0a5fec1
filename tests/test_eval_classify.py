"""Classification accuracy: Hungarian mapping on permuted labels, held-out split, table."""

import numpy as np
import pytest

from cadon_viz.data import Dataset
from cadon_viz.eval.classify import classify_table, held_out_split, markdown_table
from cadon_viz.eval.classify import score as classify_score
from cadon_viz.graph.classes import hungarian_mapping
from cadon_viz.graph.features import make_featuriser
from cadon_viz.testing import write_tinted_instances


def test_mapping_recovers_a_permutation():
    labels = np.array([0, 0, 1, 1, 2, 2, 2])
    clusters = np.array([2, 2, 0, 0, 1, 1, 0])  # a relabelling with one mistake
    assert hungarian_mapping(clusters, labels) == {2: 0, 0: 1, 1: 2}


def test_score_on_planted_blobs_with_permuted_labels():
    rng = np.random.default_rng(0)
    centres = rng.normal(size=(3, 8)) * 10
    y = rng.integers(0, 3, 300)
    x = centres[y] + rng.normal(size=(300, 8))
    perm = np.array([2, 0, 1])
    s = classify_score(x[:200], perm[y[:200]], x[200:], perm[y[200:]], k=3)
    assert s["accuracy"] == 1.0 and s["nmi"] == pytest.approx(1.0) and s["ari"] == pytest.approx(1)
    noise = classify_score(rng.normal(size=(200, 8)), y[:200], rng.normal(size=(100, 8)),
                           y[200:], k=3)
    assert noise["accuracy"] < 0.6


@pytest.fixture(scope="module")
def tinted(tmp_path_factory):
    return Dataset.open(write_tinted_instances(tmp_path_factory.mktemp("classify")))


def test_held_out_split_keeps_instances_known(tinted):
    split = held_out_split(tinted)
    assert len(split.train) == 4 and len(split.test) == 4
    train_objects = {s.meta.objects[0].object for s in split.train}
    assert {s.meta.objects[0].object for s in split.test} == train_objects
    assert not {s.name for s in split.train} & {s.name for s in split.test}


def test_raw_pixels_separate_tinted_categories(tinted):
    results = classify_table(tinted, {"raw": make_featuriser("raw")}, n_train=16, n_test=16)
    assert list(results) == ["raw (full model)", "raw"]  # the full model, then the baseline
    for row in results.values():
        assert row["category"]["accuracy"] == 1.0 and row["input"] == "raw"
        assert row["category"]["k"] == 2 and row["instance"]["k"] == 4
    assert results["raw (full model)"]["model"] == "full"
    table = markdown_table(results)
    assert "| raw | graph + projection + K-means | 1.000 |" in table
    assert "| raw | K-means on features | 1.000 |" in table
    assert "16 training images, 16 test images" in table
    baseline = classify_table(tinted, {"raw": make_featuriser("raw")}, n_train=16, n_test=16,
                              full_model=False)
    assert list(baseline) == ["raw"] and baseline["raw"] == results["raw"]


def test_full_model_uses_the_projection_of_the_graph(tinted, monkeypatch):
    """The full model's rows come from K-means of the projected features, not the raw ones."""
    import cadon_viz.eval.classify as classify

    calls = []

    def constant_projection(features, sequence, seed, steps=500, graph_config=None):
        calls.append((features.shape, len(np.unique(sequence)), graph_config))
        return lambda x: np.zeros((len(x), 2), np.float32) + np.arange(len(x))[:, None] % 2

    monkeypatch.setattr(classify, "full_model_projection", constant_projection)
    results = classify_table(tinted, {"raw": make_featuriser("raw")}, n_train=16, n_test=16)
    assert calls and calls[0][1] == 4  # one graph node per training sequence
    assert calls[0][2].n_global == 300 and calls[0][2].seed == 0  # the paper's N_g
    assert results["raw (full model)"]["category"]["accuracy"] < 1.0
    again = classify_table(tinted, {"raw": make_featuriser("raw")}, n_train=16, n_test=16,
                           seed=3, n_global=7)
    assert calls[-1][2].n_global == 7 and calls[-1][2].seed == 3
    assert again["raw (full model)"]["sizes"]["graph_n_global"] == 7
    assert "frames, N_g = 7." in markdown_table(again)
    with pytest.raises(ValueError, match="n_global"):
        classify_table(tinted, {"raw": make_featuriser("raw")}, n_train=16, n_test=16,
                       n_global=0)


def test_tsne_sample_embed_and_plot(tinted, tmp_path):
    import torch

    from cadon_viz.eval.tsne import embed, plot_tsne, sample_pixels

    class Colour:
        def describe(self, images):
            return torch.from_numpy(np.asarray(images)).permute(0, 3, 1, 2).float() / 255

    sample = sample_pixels(tinted, Colour(), n_images=8, n_pixels=30)
    assert sample.descriptors.shape == (240, 3)
    assert set(sample.categories) <= {"red", "blue"} and len(sample.instances) == 240
    xy = embed(sample.descriptors)
    assert xy.shape == (240, 2) and np.isfinite(xy).all()
    # colour descriptors separate the tinted categories: nearest neighbours share a category
    d = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.eye(240) * 1e9
    nn_same = np.mean(sample.categories[d.argmin(1)] == sample.categories)
    assert nn_same > 0.9
    out = plot_tsne([("colour", xy, sample), ("colour again", xy, sample)], tmp_path / "t.png")
    assert out.stat().st_size > 10_000


def test_classify_command_writes_table(tinted, tmp_path, capsys):
    from cadon_viz.cli import main

    with pytest.raises(SystemExit) as e:
        main(["eval", "classify", str(tinted.root), "--featurisers", "raw", "--n-train", "16",
              "--n-test", "16", "--out", str(tmp_path)])
    assert e.value.code == 0
    assert "| raw | graph + projection + K-means | 1.000 |" in (tmp_path / "table.md").read_text()
    with pytest.raises(SystemExit) as e:
        main(["eval", "classify", str(tinted.root), "--featurisers", "nope", "--out",
              str(tmp_path)])
    assert e.value.code == 1 and "unknown featuriser 'nope'" in capsys.readouterr().out
