"""The report's similarity-graph section: the stored diagnostics and the build settings."""

from __future__ import annotations

import dataclasses

import numpy as np

from cadon_viz.eval.report import build_report
from cadon_viz.graph.diagnostics import graph_diagnostics
from cadon_viz.graph.similarity import GraphConfig, build_similarity_graph


def test_report_shows_the_graph_diagnostics(tmp_path):
    rng = np.random.default_rng(0)
    seq = np.repeat(np.arange(4), 6)
    feats = (np.array([[0.0, 0.0], [5.0, 5.0]])[seq // 2] + 0.1 * rng.standard_normal((24, 2)))
    graph = build_similarity_graph(feats.astype(np.float32), seq, labels=["a", "a", "b", "b"],
                                   config=GraphConfig(n_global=2), featuriser="raw")
    graph = dataclasses.replace(graph, diagnostics=graph_diagnostics(graph))
    graph.save(tmp_path / "results" / "graph" / "graph.npz")
    report = build_report(tmp_path / "results", tmp_path / "report.md")
    text = report.read_text()
    assert "## Similarity graph: graph" in text and "featuriser `raw`" in text
    precision = graph.diagnostics["edge_precision"]
    assert f"| share of W's weight on same-category edges | {precision:.3f} |" in text
    assert '"n_global": 2' in text
