"""The servers' Origin check (cadon_viz/web_origin.py): the pure decision, then raw websocket
handshakes (the `websockets` client, which sends whatever Origin it is told to) against a
bare viser server, the app and a `cadon-label serve` subprocess. Only 127.0.0.1 is
contacted; other origins exist only as header values."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest
from bad_input_support import run_cli

from cadon_viz.errors import OptionError
from cadon_viz.testing import cadon_label, free_port, make_dataset, served
from cadon_viz.web_origin import (
    OriginGuard,
    allowed_origins,
    check_allow_origins,
    origin_allowed,
    parse_origin,
)

SCHEMA = Path(__file__).resolve().parents[1] / "labelling" / "schemas" / "shipped.yaml"
FOREIGN = "http://evil.example"
TRUSTED = "http://trusted.example:9999"

# ------------------------------------------------------------------ the pure decision


def test_parse_origin_normalises_and_rejects_what_is_no_origin():
    assert parse_origin("http://127.0.0.1:8080") == ("http", "127.0.0.1", 8080)
    assert parse_origin("HTTP://LocalHost:8080") == ("http", "localhost", 8080)
    assert parse_origin("http://[::1]:8080") == ("http", "::1", 8080)
    assert parse_origin("http://example.org") == ("http", "example.org", 80)
    assert parse_origin("https://example.org") == ("https", "example.org", 443)
    for bad in ("null", "", "file://", "ws://127.0.0.1:8080", "http://127.0.0.1:8080/x",
                "http://127.0.0.1:99999", "http://u@127.0.0.1:8080", "127.0.0.1:8080",
                "http://127.0.0.1:8080?a", "http://"):
        assert parse_origin(bad) is None, bad


def test_loopback_origins_of_the_port_are_allowed():
    for origin in ("http://127.0.0.1:8080", "http://localhost:8080", "http://[::1]:8080",
                   "http://LOCALHOST:8080"):
        assert origin_allowed(origin, 8080), origin


def test_foreign_origins_are_refused():
    for origin in (FOREIGN, "http://evil.example:8080", "https://127.0.0.1:8080",
                   "http://127.0.0.1:8081", "http://127.0.0.1", "http://localhost.evil:8080",
                   "http://127.0.0.2:8080", "null", "http://127.0.0.1:8080/", "garbage"):
        assert not origin_allowed(origin, 8080), origin


def test_no_origin_header_is_allowed():
    """Browsers always send Origin on a websocket handshake; none means a program."""
    assert origin_allowed(None, 8080)


def test_bound_host_is_allowed_wildcards_are_not_origins():
    assert origin_allowed("http://myhost:8080", 8080, hosts=("myhost",))
    assert origin_allowed("http://10.1.2.3:8080", 8080, hosts=("0.0.0.0", "10.1.2.3"))
    assert origin_allowed("http://[fe80::1]:8080", 8080, hosts=("[FE80::1]",))
    assert origin_allowed("http://10.1.2.3:8080", 8080, hosts=("::ffff:10.1.2.3",))
    assert not origin_allowed("http://myhost:8080", 8080, hosts=("otherhost",))
    assert allowed_origins(8080, hosts=("0.0.0.0", "::", "")) == allowed_origins(8080)
    assert not origin_allowed("http://0.0.0.0:8080", 8080, hosts=("0.0.0.0",))


def test_allow_origin_adds_exactly_what_it_names():
    extra = check_allow_origins(["https://labels.example/", "http://myhost:9000"])
    assert extra == (("https", "labels.example", 443), ("http", "myhost", 9000))
    assert origin_allowed("https://labels.example", 8080, extra=extra)
    assert origin_allowed("https://labels.example:443", 8080, extra=extra)
    assert origin_allowed("http://myhost:9000", 8080, extra=extra)
    assert not origin_allowed("http://labels.example", 8080, extra=extra)
    assert not origin_allowed("http://myhost:8080", 8080, extra=extra)


def test_bad_allow_origin_names_the_option():
    for bad in ("myhost:8080", "ftp://myhost", "http://myhost/app", "*", "null"):
        with pytest.raises(OptionError, match=r"^--allow-origin: .* is not an origin"):
            check_allow_origins([bad])


# ------------------------------------------------------------------ raw websocket handshakes


def _viser_protocol() -> str:
    import viser

    return f"viser-v{viser.__version__}"


def _handshake(port: int, origin: str | None) -> int:
    """101 when the websocket opened (and the server's first message arrived), else the
    HTTP status the server refused it with."""
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    try:
        with connect(f"ws://127.0.0.1:{port}", origin=origin, open_timeout=60,
                     subprotocols=[_viser_protocol()]) as ws:
            ws.recv(timeout=60)
            return 101
    except InvalidStatus as e:
        return e.response.status_code


def test_guard_on_a_bare_viser_server():
    import viser

    warnings: list[str] = []
    port = free_port()
    server = OriginGuard("127.0.0.1", ["http://trusted.example:9999"], warn=warnings.append
                         ).start(lambda: viser.ViserServer("127.0.0.1", port, verbose=False))
    try:
        assert _handshake(port, FOREIGN) == 403
        assert _handshake(port, FOREIGN) == 403
        assert warnings == [f"WARNING refused a websocket from the page at '{FOREIGN}': not "
                            f"this server's page (add --allow-origin {FOREIGN} if you trust "
                            f"it)"]  # once per origin
        assert _handshake(port, f"http://127.0.0.1:{port + 1}") == 403
        assert _handshake(port, f"http://127.0.0.1:{port}") == 101
        assert _handshake(port, f"http://localhost:{port}") == 101
        assert _handshake(port, "http://trusted.example:9999") == 101
        assert _handshake(port, None) == 101
        # the client's files are still served
        from urllib.request import urlopen

        with urlopen(f"http://127.0.0.1:{port}/", timeout=30) as r:
            assert r.status == 200 and b"<html" in r.read().lower()
    finally:
        server.stop()


def test_guard_refuses_a_server_it_could_not_hook():
    class Plain:
        stopped = False

        def stop(self):
            Plain.stopped = True

    with pytest.raises(RuntimeError, match="cannot check Origin"):
        OriginGuard("127.0.0.1").start(Plain)
    assert Plain.stopped


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    ds = make_dataset(tmp_path_factory.mktemp("ds"), n_scenes=1, n_frames=2, mesh=False)
    with served(ds) as app:
        yield app


def test_app_refuses_a_foreign_origin_and_accepts_its_own(app):
    assert _handshake(app.port, FOREIGN) == 403
    assert _handshake(app.port, f"http://localhost:{app.port + 1}") == 403
    assert _handshake(app.port, app.url) == 101
    assert _handshake(app.port, f"http://localhost:{app.port}") == 101


@pytest.fixture(scope="module")
def label_server(tiny_sim, tmp_path_factory):
    """`cadon-label serve` in a subprocess, with one --allow-origin."""
    port = free_port()
    out = tmp_path_factory.mktemp("labels") / "tiny"
    log = tmp_path_factory.mktemp("log") / "serve.log"
    cmd = [*cadon_label(), "serve", str(tiny_sim), "--schema", str(SCHEMA), "--out", str(out),
           "--port", str(port), "--annotator", "tester", "--allow-origin", TRUSTED]
    with open(log, "wb") as sink:
        proc = subprocess.Popen(cmd, stdout=sink, stderr=subprocess.STDOUT,
                                env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        deadline = time.monotonic() + 180  # imports torch and viser; slow on a busy machine
        while b"cadon-label serving" not in log.read_bytes():
            assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.1)
        yield port, log
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)


def test_label_server_refuses_a_foreign_origin_and_accepts_its_own(label_server):
    port, log = label_server
    assert _handshake(port, FOREIGN) == 403
    assert _handshake(port, f"http://127.0.0.1:{port}") == 101
    assert _handshake(port, f"http://[::1]:{port}") == 101
    assert _handshake(port, TRUSTED) == 101  # --allow-origin
    assert f"WARNING refused a websocket from the page at '{FOREIGN}'" in log.read_text()


def test_cadon_viz_serve_allow_origin_reaches_the_server(tmp_path):
    from cadon_viz.viz.commands import build_app

    make_dataset(tmp_path / "ds", n_scenes=1, n_frames=2, mesh=False)
    app = build_app(tmp_path / "ds", [], "127.0.0.1", free_port(), allow_origin=[TRUSTED])
    try:
        assert _handshake(app.port, TRUSTED) == 101
        assert _handshake(app.port, FOREIGN) == 403
    finally:
        app.stop()


def test_serve_refuses_a_bad_allow_origin_before_loading(capsys, tmp_path, tiny_sim):
    from cadon_viz.cli import label_main, main

    for entry, args in ((main, ["serve", tmp_path / "no-dataset"]),
                        (label_main, ["serve", tiny_sim, "--schema", SCHEMA, "--out",
                                      tmp_path / "o"])):
        code, text = run_cli(capsys, *args, "--port", free_port(), "--allow-origin",
                             "myhost:8080", entry=entry)
        assert code == 1, text
        assert text.strip().splitlines() == [
            "ERROR --allow-origin: 'myhost:8080' is not an origin: give scheme://host[:port] "
            "with scheme http or https, e.g. http://myhost:8080"], text
    assert not (tmp_path / "o").exists()
