"""``--rerun FILE.rrd``: the recording holds the cameras, images, depth, meshes, the graph
and the matches the app shows (read back with rerun.chunk.RrdReader)."""

from __future__ import annotations

from collections import defaultdict

from cadon_viz.testing import make_dataset, make_graph
from cadon_viz.viz.context import AppContext
from cadon_viz.viz.matching import match_one
from cadon_viz.viz.models import standin_models
from cadon_viz.viz.rerun_export import RerunLog


def _components(path) -> dict[str, set[str]]:
    from rerun.chunk import RrdReader

    out: dict[str, set[str]] = defaultdict(set)
    for chunk in RrdReader(path).stream():
        out[chunk.entity_path].update(chunk.to_record_batch().schema.names)
    return out


def test_rerun_file_holds_what_the_app_shows(tmp_path):
    ds = make_dataset(tmp_path / "ds", n_scenes=2, width=48, height=36, n_frames=4)
    path = tmp_path / "app.rrd"
    log = RerunLog(path)
    ctx = AppContext.create(ds, standin_models(), graph=make_graph(ds), rerun=log)
    log.log_dataset(ctx)
    src, tgt = ctx.frame_keys()[0], ctx.frame_keys()[-1]
    results = []
    for m in ctx.models:
        query = ctx.descriptors.get(src, m.name)[:, 10, 20]
        results.append(match_one(m.name, query, ctx.frames.get(tgt),
                                 ctx.descriptors.get(tgt, m.name), (20, 10), m.kernel))
    log.log_matches(src, (20, 10), [tgt], results)
    log.close()

    c = _components(path)
    cam = "/scenes/seq_00/camera"
    assert {"Transform3D:translation", "Pinhole:image_from_camera"} <= c[cam]
    assert "Image:buffer" in c[f"{cam}/rgb"]
    assert "DepthImage:buffer" in c[f"{cam}/depth"]
    assert "SegmentationImage:buffer" in c[f"{cam}/mask"]
    assert {"Mesh3D:vertex_positions", "Mesh3D:triangle_indices"} <= c["/scenes/seq_01/mesh"]
    assert {"GraphNodes:node_ids", "GraphNodes:positions", "GraphEdges:edges"} <= c["/graph"]
    assert "Points2D:positions" in c["/matches/source"]
    for m in ("position", "colour"):
        assert "Points2D:positions" in c[f"/matches/{m}/t1"]
        assert "EncodedImage:blob" in c[f"/matches/{m}/t1/heatmap"]
        assert "Scalars:scalars" in c[f"/matches/{m}/t1/distance"]
        assert "Points3D:positions" in c[f"/matches/{m}/t1/grasp"]
