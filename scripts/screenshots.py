"""Screenshots of the demo app for docs/quickstart.md, taken in headless chromium.

Usage: ``.venv/bin/python scripts/screenshots.py [--data data/demo] [--out docs/images]``.
Starts the embedded default (demo dataset + checkpoints/, the clutter frames described at the
demo's scale, 2x the training size; ``--clutter-scale K`` takes K, as
`cadon-viz demo --clutter-scale K`), opens each panel, makes a real click on the Match
panel's source image, and writes
quickstart_{scenes,match,tsne,graph}.png, the same click with *Search above the table* on
(quickstart_match_above_table.png), the Match panel's descriptor-colour view
(quickstart_match_descriptors.png, full images, and quickstart_match_descriptors_objects.png,
object-masked) and the Scenes panel's reconstruction in DON+Soft's descriptor colours
(quickstart_scenes_descriptors.png). Also prints how long the
app took from start to a page that answers a click, and for each model and target what the
click's best match landed on (the dataset's instance masks, to report only).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def print_landing(data: Path, source, targets, results) -> None:
    """For each match of the click: the target, the model and what it landed on."""
    from cadon_viz.data import Dataset
    from cadon_viz.eval.landing import main_object, outcome
    from cadon_viz.viz.cache import frame_label

    ds = Dataset.open(data)
    src = ds.scene(source[0])
    clicked = main_object(src)
    if clicked is None:
        raise SystemExit(f"{src.path}: the source frame needs one labelled object")
    by_label = {frame_label(k): k for k in targets}
    for res in results:
        scene, index = by_label[res.target]
        ids = ds.scene(scene).frame(index).instance_mask()
        objects = {o.instance_id: o for o in ds.scene(scene).meta.objects}
        hit = objects.get(int(ids[res.uv[1], res.uv[0]]))
        print(f"click on {clicked.object} ({clicked.category}) -> {res.target}, {res.model}: "
              f"{outcome(ids[res.uv[1], res.uv[0]], objects, clicked)}"
              f" ({hit.object if hit else 'no object'})")


def shoot_above_table(page, match, args) -> None:
    """The same click with *Search above the table* on (quickstart_match_above_table.png),
    where each match landed, then the option off again."""
    before = match.clicks
    match.above_table_checkbox.value = True
    time.sleep(1.0)
    if match.clicks == before:  # the option re-runs the last click; run it if it did not
        match.click(match.last_pixel)
    deadline = time.perf_counter() + 60
    while match.clicks == before and time.perf_counter() < deadline:
        time.sleep(0.1)
    time.sleep(1.5)
    print("with Search above the table:")
    print_landing(args.data, match.source, match.targets, match.last_results)
    page.screenshot(path=str(args.out / "quickstart_match_above_table.png"))
    shown = match.clicks
    match.above_table_checkbox.value = False
    time.sleep(1.0)
    if match.clicks == shown:  # as above: the plain search's matches again for what follows
        match.click(match.last_pixel)


def shoot_descriptor_views(page, session, out: Path) -> None:
    """The Match panel's descriptor colours, full and object-masked, after the click."""
    match = session.match
    for masked, name in ((False, "quickstart_match_descriptors.png"),
                         (True, "quickstart_match_descriptors_objects.png")):
        match.set_view("descriptors", masked=masked)
        page.wait_for_selector("[data-descriptor-row] svg", timeout=60_000)
        page.locator("[data-descriptor-row]").last.scroll_into_view_if_needed()
        time.sleep(1.5)
        page.screenshot(path=str(out / name))
    match.set_view("heatmap", masked=False)


def shoot_scene_descriptors(page, session, out: Path) -> None:
    """The Scenes panel's reconstruction in the last model's descriptor colours (frustums
    and point cloud hidden, so the mesh shows whole)."""
    from cadon_viz.testing import wait_camera, wait_text

    scenes = session.scenes
    session.show("Scenes")
    wait_camera(session, session.client.camera.position)
    scenes.show_frustums.value = False
    scenes.show_cloud.value = False
    scenes.set_colours(session.app.ctx.models[-1].name)
    wait_text(page, "descriptors (each vertex", timeout=60_000)
    time.sleep(2.0)
    page.screenshot(path=str(out / "quickstart_scenes_descriptors.png"))
    scenes.set_colours(None)
    scenes.show_frustums.value = True
    scenes.show_cloud.value = True


def main() -> None:
    from cadon_viz.demo import DEMO_CLUTTER_SCALE

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=REPO / "data" / "demo")
    parser.add_argument("--checkpoints", type=Path, default=REPO / "checkpoints")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "images")
    parser.add_argument("--clutter-scale", type=float, default=DEMO_CLUTTER_SCALE,
                        help="clutter frames described at this multiple of the training size")
    args = parser.parse_args()

    from playwright.sync_api import sync_playwright

    from cadon_viz.demo import prepare_demo, start_app
    from cadon_viz.testing import (
        canvas_click,
        free_port,
        launch_chromium,
        open_page,
        show_match,
        wait_camera,
        wait_text,
    )

    t0 = time.perf_counter()
    if prepare_demo(args.data, progress=False):
        raise SystemExit("the demo dataset has problems")
    app = start_app(args.data, args.checkpoints, port=free_port(),
                    clutter_scale=args.clutter_scale)
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        with sync_playwright() as p:
            browser = launch_chromium(p)
            page, session = open_page(app, browser, {"width": 1400, "height": 850})
            wait_camera(session, session.client.camera.position)
            time.sleep(2.0)
            page.screenshot(path=str(args.out / "quickstart_scenes.png"))

            match = session.match
            clutter = [k for k in app.ctx.frame_keys() if k[0].startswith("clutter")]
            sources = [k for k in app.ctx.frame_keys() if k[0].startswith("test")]
            if sources:
                match.set_source(sources[0])
            if clutter:
                match.set_targets(clutter[:2])
            show_match(page, session)
            keys = [match.source, *match.targets]
            while any(app.ctx.descriptors.peek(k, m.name) is None
                      for k in keys for m in app.ctx.models):
                time.sleep(0.1)
            mask = app.ctx.frames.get(match.source).mask
            rows, cols = mask.nonzero()
            canvas_click(page, session, int(cols.mean()), int(rows.mean()))
            wait_text(page, "Click 1:", timeout=60_000)
            print(f"from start to a page that answers a click: {time.perf_counter() - t0:.1f} s")
            print_landing(args.data, match.source, match.targets, match.last_results)
            time.sleep(1.5)
            page.screenshot(path=str(args.out / "quickstart_match.png"))
            shoot_above_table(page, match, args)
            shoot_descriptor_views(page, session, args.out)

            session.show("TSNE")
            session.tsne.compute(wait=True)
            time.sleep(2.0)
            page.screenshot(path=str(args.out / "quickstart_tsne.png"))

            session.show("Graph")
            # W is all zero for the shipped demo graph (see docs/graph.md); edges by similarity
            session.graph.edge_kind.value = "similarity"
            session.graph.min_weight.value = 0.6
            session.graph.draw()
            time.sleep(2.0)
            page.screenshot(path=str(args.out / "quickstart_graph.png"))
            shoot_scene_descriptors(page, session, args.out)
            store = app.ctx.descriptors.projections
            print(f"descriptor projections read from their files: {store.loads}, "
                  f"fitted: {store.fits}")
            browser.close()
    finally:
        app.stop()
    print(f"wrote {args.out}/quickstart_*.png")


if __name__ == "__main__":
    main()
