"""The Origin check in a real chromium: a page of another site (a plain http.server on
another 127.0.0.1 port) runs ``new WebSocket("ws://127.0.0.1:PORT")`` against the app and
the labelling server and must be refused, while each server's own page still loads and
connects. Only 127.0.0.1 is contacted."""

from __future__ import annotations

import http.server
import threading
from functools import partial
from pathlib import Path

import pytest

from cadon_viz.testing import (
    CHROMIUM,
    LabelDriver,
    Server,
    free_port,
    make_dataset,
    open_page,
    served,
)

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian chromium at /usr/bin/chromium"),
]
SCHEMA = Path(__file__).resolve().parents[1] / "labelling" / "schemas" / "shipped.yaml"

# Opens a websocket as a page's script would (with viser's subprotocol, so that an accepted
# connection stays open) and reports what the page saw: "open", "error", "close CODE".
PROBE = """([url, protocol]) => new Promise(resolve => {
    const seen = [];
    const ws = new WebSocket(url, [protocol]);
    ws.onopen = () => { seen.push("open"); ws.close(); };
    ws.onerror = () => seen.push("error");
    ws.onclose = e => { seen.push("close " + e.code); resolve(seen); };
    setTimeout(() => { seen.push("timeout"); resolve(seen); }, 60000);
})"""



@pytest.fixture(scope="module")
def foreign_site(tmp_path_factory):
    """Another site: a plain http.server on another 127.0.0.1 port."""
    root = tmp_path_factory.mktemp("foreign_site")
    (root / "index.html").write_text("<!doctype html><title>another site</title><p>hello")
    handler = partial(http.server.SimpleHTTPRequestHandler, directory=str(root))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", free_port()), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}/"
    httpd.shutdown()
    httpd.server_close()


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    ds = make_dataset(tmp_path_factory.mktemp("ds"), n_scenes=1, n_frames=2, mesh=False)
    with served(ds) as app:
        yield app


@pytest.fixture(scope="module")
def label_server(tiny_sim, tmp_path_factory):
    s = Server(tiny_sim, SCHEMA, tmp_path_factory.mktemp("labels") / "tiny")
    yield s
    s.stop()


def _protocol() -> str:
    import viser

    return f"viser-v{viser.__version__}"


def _probe(browser, page_url: str, port: int) -> list[str]:
    """What a page at ``page_url`` sees when its script opens ws://127.0.0.1:PORT."""
    page = browser.new_page()
    try:
        page.goto(page_url)
        return page.evaluate(PROBE, [f"ws://127.0.0.1:{port}", _protocol()])
    finally:
        page.close()


def _refused(seen: list[str]) -> bool:
    return "open" not in seen and "timeout" not in seen and seen[-1].startswith("close")


def test_another_sites_page_cannot_connect_to_the_app(app, browser, foreign_site):
    seen = _probe(browser, foreign_site, app.port)
    assert _refused(seen), seen
    # the same script on the app's own origin opens: the probe itself works
    assert "open" in _probe(browser, app.url, app.port)


def test_the_apps_own_page_still_loads_and_connects(app, browser):
    page, session = open_page(app, browser)  # waits for the client session and the canvas
    try:
        assert session.client.client_id in app.sessions()
    finally:
        page.close()


def test_another_sites_page_cannot_connect_to_the_labelling_server(label_server, browser,
                                                                   foreign_site):
    seen = _probe(browser, foreign_site, label_server.port)
    assert _refused(seen), seen
    assert "open" in _probe(browser, label_server.url, label_server.port)
    # the labelling page itself works: its panel arrives over the websocket
    d = LabelDriver(browser, label_server.url)
    try:
        assert "Click mode" in d.text()
    finally:
        d.close()
