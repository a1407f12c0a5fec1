"""The browser app: one :class:`viser.ViserServer`, one session per connected client.

Shared, read-mostly state lives in :class:`~cadon_viz.viz.context.AppContext` (the
dataset, the models, the frame and descriptor caches, meshes, the graph, the TSNE
results), each cache behind its own lock. The panels each client gets are the
factories of :data:`PANELS`. Everything a client selects lives
in its :class:`ClientSession`, kept in a dict keyed by client id under
:attr:`App._lock`; a client's scene nodes and GUI are client-scoped, so two
browsers never see each other's selections.

Example:
    >>> app = App(AppContext.create(Dataset.open("data/demo"), standin_models()))  # doctest: +SKIP
    >>> app.wait()                                                                # doctest: +SKIP
"""

from __future__ import annotations

import gc
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from cadon_viz.viz.context import AppContext
from cadon_viz.viz.panels.base import Panel
from cadon_viz.viz.panels.graph import GraphPanel
from cadon_viz.viz.panels.match import MatchPanel
from cadon_viz.viz.panels.scenes import ScenesPanel
from cadon_viz.viz.panels.tsne import TsnePanel

if TYPE_CHECKING:
    import viser

# factory(ctx, client, session) of one panel of one client
PanelFactory = Callable[[AppContext, "viser.ClientHandle", "ClientSession"], Panel]
PanelFactories = dict[str, PanelFactory]

# The panels of every client, in switcher order (the first is shown first); App(panels=...)
# replaces them (e.g. labelling mode). A new panel: its module in panels/ and one line here.
PANELS: PanelFactories = {
    "Scenes": lambda ctx, client, session: ScenesPanel(ctx, client),
    "Match": lambda ctx, client, session: MatchPanel(ctx, client),
    "TSNE": lambda ctx, client, session: TsnePanel(ctx, client),
    "Graph": lambda ctx, client, session: GraphPanel(ctx, client,
                                                     on_open_scene=session.open_scene),
}


class ClientSession:
    """Everything one browser tab selected, and its panels.

    Args:
        app: The app.
        client: The browser tab.
        panels: Panel factories to build instead of :data:`PANELS` (e.g. labelling mode).
    """

    def __init__(self, app: App, client: viser.ClientHandle,
                 panels: PanelFactories | None = None):
        self.app = app
        self.client = client
        self.lock = threading.RLock()
        self.active = ""
        factories = PANELS if panels is None else panels
        if len(factories) > 1:
            switch = client.gui.add_button_group("Panel", options=list(factories))
            switch.on_click(lambda event: self.show(str(event.target.value)))
        self.panels = {name: make(app.ctx, client, self) for name, make in factories.items()}
        self.show(next(iter(factories)))

    @property
    def scenes(self) -> ScenesPanel:
        return self.panels["Scenes"]

    @property
    def match(self) -> MatchPanel:
        return self.panels["Match"]

    @property
    def tsne(self) -> TsnePanel:
        return self.panels["TSNE"]

    @property
    def graph(self) -> GraphPanel:
        return self.panels["Graph"]

    def show(self, name: str) -> None:
        """Shows one panel (its GUI folder and scene nodes) and hides the others."""
        if name not in self.panels:
            raise ValueError(f"unknown panel {name!r}; choose one of {tuple(self.panels)}")
        with self.lock:
            self.active = name
            for key, panel in self.panels.items():
                panel.set_visible(key == name)
            self.panels[name].on_show()

    def open_scene(self, scene: str) -> None:
        """Switches to the Scenes panel on ``scene``."""
        self.scenes.select_scene(scene)
        self.show("Scenes")


class App:
    """The viser server and its client sessions.

    Args:
        ctx: Shared state.
        host: Interface to bind (localhost unless asked otherwise).
        port: TCP port.
        panels: Panel factories for every client instead of :data:`PANELS`.
        allow_origins: Origins, besides the server's own, whose pages may connect
            (``--allow-origin``; see :mod:`cadon_viz.web_origin`).
    """

    def __init__(self, ctx: AppContext, host: str = "127.0.0.1", port: int = 8080,
                 panels: PanelFactories | None = None, allow_origins: Sequence[str] = ()):
        import viser

        from cadon_viz.web_origin import OriginGuard

        self.ctx = ctx
        # each model's descriptor-colour projection: read from beside its checkpoint, or
        # fitted (and saved) once, off the click path
        ctx.descriptors.projections.fit_in_background()
        self.panel_factories = panels
        self._lock = threading.Lock()
        self._sessions: dict[int, ClientSession] = {}
        # websockets from other sites' pages are refused (Origin check, HTTP 403)
        self.server = OriginGuard(host, allow_origins).start(
            lambda: viser.ViserServer(host=host, port=port, verbose=False))
        self.server.gui.configure_theme(control_width="large", dark_mode=False)
        self.server.scene.set_up_direction("+z")
        # In a software-rendered browser (no GPU) shadow maps, which draw every mesh
        # again per cascade, tripled the frame time, and image-based lighting costs a
        # fifth of it; the default lights alone light a vertex-coloured TSDF mesh well.
        self.server.scene.configure_default_lights(True, cast_shadow=False)
        self.server.scene.configure_environment_map(None)
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        if ctx.rerun is not None:
            ctx.rerun.log_dataset(ctx)
        # Hundreds of thousands of long-lived objects (torch, viser, the dataset) exist by
        # now; leaving them out of garbage collection keeps a full collection from
        # landing in the middle of a click.
        gc.freeze()

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.port}"

    def _connect(self, client: viser.ClientHandle) -> None:
        session = ClientSession(self, client, self.panel_factories)
        with self._lock:
            self._sessions[client.client_id] = session

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._sessions.pop(client.client_id, None)

    def sessions(self) -> dict[int, ClientSession]:
        """A snapshot of the connected sessions, by client id."""
        with self._lock:
            return dict(self._sessions)

    def wait_for_sessions(self, n: int, timeout: float = 30.0) -> list[ClientSession]:
        """Blocks until at least ``n`` clients are connected and set up."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            sessions = self.sessions()
            if len(sessions) >= n:
                return [sessions[k] for k in sorted(sessions)]
            time.sleep(0.05)
        raise TimeoutError(f"{n} client(s) did not connect within {timeout} s")

    def wait(self) -> None:
        """Serves until interrupted."""
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
        finally:
            self.stop()

    def stop(self) -> None:
        gc.unfreeze()  # see __init__
        self.server.stop()
        if self.ctx.rerun is not None:
            self.ctx.rerun.close()


def find_graph(paths: list[Path]) -> Path | None:
    """The first ``graph.npz`` inside the given run folders, if any."""
    for p in paths:
        candidate = Path(p) / "graph.npz" if Path(p).is_dir() else None
        if candidate is not None and candidate.is_file():
            return candidate
    return None
