"""The Graph panel's pure helpers: which edges it draws first and the diagnostics it shows."""

from __future__ import annotations

import numpy as np

from cadon_viz.graph.similarity import GraphConfig, build_similarity_graph
from cadon_viz.viz.panels.graph import default_edges, diagnostics_markdown


def small_graph():
    rng = np.random.default_rng(0)
    centres = np.array([[0.0, 0.0], [5.0, 5.0]])
    seq = np.repeat(np.arange(4), 6)
    feats = centres[seq // 2] + 0.1 * rng.standard_normal((24, 2))
    return build_similarity_graph(feats.astype(np.float32), seq, labels=["a", "a", "b", "b"],
                                  config=GraphConfig(n_global=2))


def test_edges_by_w_once_w_has_weight():
    import dataclasses

    graph = small_graph()
    assert (graph.W > 0).any() and default_edges(graph) == "W"
    empty = dataclasses.replace(graph, W=np.zeros_like(graph.W))
    assert default_edges(empty) == "similarity"
    assert default_edges(None) == "W"


def test_diagnostics_table_lists_the_stored_figures():
    import dataclasses

    from cadon_viz.graph.diagnostics import graph_diagnostics

    graph = small_graph()
    assert diagnostics_markdown(graph) == ""  # none stored
    figures = graph_diagnostics(graph)
    text = diagnostics_markdown(dataclasses.replace(graph, diagnostics=figures))
    assert "W's weight on same-category edges" in text
    assert "DON+Soft negatives of another category" in text
    assert f"{figures['edge_precision']:.3f}" in text
