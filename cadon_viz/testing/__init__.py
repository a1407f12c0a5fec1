"""Synthetic datasets and browser drivers for the tests, the benchmarks and the scripts.

Nothing here is used by the commands. The scenes are rendered exactly by ray casting and
written through :class:`cadon_viz.data.SceneWriter`; the drivers run a real headless
chromium against the app or the labelling tool. Playwright is a test-only dependency
(``pip install -e .[test]``): the drivers receive a playwright browser or import it inside
the functions that need one, so importing this package never needs it.

Modules:
    spheres: shaded spheres on a ring of cameras (``write_sphere_scene``).
    textured: a textured sphere, occluder and floor for the Dense Object Nets tests.
    datasets: sphere datasets with TSDF meshes and a similarity graph, for the app.
    browser: the headless chromium, its viewport, a free loopback port.
    app_driver: the browser app served and clicked in chromium.
    label_driver: ``cadon-label serve`` in a subprocess and a tab that labels with it.
"""

from cadon_viz.testing.app_driver import (
    canvas_click,
    match_page,
    open_page,
    served,
    show_match,
    wait_camera,
    wait_text,
    world_to_canvas,
)
from cadon_viz.testing.browser import (
    CHROMIUM,
    CHROMIUM_ARGS,
    VIEWPORT,
    free_port,
    hide_notifications,
    launch_chromium,
)
from cadon_viz.testing.datasets import make_dataset, make_graph
from cadon_viz.testing.label_driver import LabelDriver, Server, cadon_label
from cadon_viz.testing.spheres import (
    write_sphere_scene,
    write_tinted_instances,
    write_two_category_spheres,
)
from cadon_viz.testing.textured import write_textured_dataset, write_textured_scene

__all__ = [
    "CHROMIUM",
    "CHROMIUM_ARGS",
    "VIEWPORT",
    "LabelDriver",
    "Server",
    "cadon_label",
    "canvas_click",
    "free_port",
    "hide_notifications",
    "launch_chromium",
    "make_dataset",
    "make_graph",
    "match_page",
    "open_page",
    "served",
    "show_match",
    "wait_camera",
    "wait_text",
    "world_to_canvas",
    "write_sphere_scene",
    "write_tinted_instances",
    "write_textured_dataset",
    "write_textured_scene",
    "write_two_category_spheres",
]
