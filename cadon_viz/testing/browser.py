"""The headless chromium of the browser tests, benchmarks and scripts.

Debian's ``/usr/bin/chromium`` with software WebGL (SwiftShader), so that viser's canvas
draws on a machine without a GPU. Playwright is not imported here: callers pass the
object that ``playwright.sync_api.sync_playwright()`` gives them.
"""

from __future__ import annotations

import socket
from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
]
VIEWPORT = {"width": 1280, "height": 800}


def free_port() -> int:
    """A loopback TCP port that was free a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def launch_chromium(playwright):
    """Launches the headless chromium through a started playwright; returns the browser."""
    return playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)


def hide_notifications(page) -> None:
    """Hides viser's toasts (e.g. 'software WebGL rendering') so screenshots are clean."""
    page.add_style_tag(content=".mantine-Notifications-root { display: none !important; }")
