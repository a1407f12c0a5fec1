"""Drives the labelling tool in a real chromium as a person would: it reads only what the
page shows, so it works against a `cadon-label serve` subprocess. Used by the labelling
browser tests, scripts/label_demo.py, scripts/review_bench.py and scripts/soak_labelling.py.

Aiming: the panel shows the frame face on, so canvas position and image pixel are related
by ``u = a * x + b``, ``v = c * y + d``. :meth:`LabelDriver.calibrate` measures the map with
two Pick clicks far apart (the panel reports the pixel of each), then any pixel can be hit.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cadon_viz.testing.browser import VIEWPORT, free_port, hide_notifications

_PICKED = re.compile(r"Click (\d+) picked \((-?[\d.]+), (-?[\d.]+)\)")
_SAVED = re.compile(r"Saved #(\d+)")


class LabelDriver:
    """One browser tab on the labelling tool."""

    def __init__(self, browser, url: str, timeout: float = 120.0):
        self.page = browser.new_page(viewport=VIEWPORT)
        self.page.goto(url)
        self.page.wait_for_selector("canvas", timeout=timeout * 1000)
        hide_notifications(self.page)
        self.wait_text("Click mode", timeout)
        self.map: tuple[float, float, float, float] | None = None

    # ------------------------------------------------------------------ reading

    def text(self) -> str:
        return self.page.inner_text("body")

    def wait_text(self, text: str, timeout: float = 60.0) -> None:
        self.page.wait_for_function("t => document.body.innerText.includes(t)", arg=text,
                                    timeout=timeout * 1000)

    def saved_serial(self) -> int:
        found = _SAVED.findall(self.text())
        return int(found[-1]) if found else 0

    # ------------------------------------------------------------------ controls

    def button(self, name: str) -> None:
        self.page.get_by_role("button", name=name, exact=True).click()

    def choose(self, label: str, option: str) -> None:
        """Picks ``option`` in the dropdown labelled ``label`` (Image, Object, Keypoint)."""
        box = self.page.get_by_label(label, exact=True)
        if box.input_value() == option:
            return
        box.click()
        self.page.get_by_role("option", name=option, exact=True).click()
        self.page.wait_for_function(
            "([l, o]) => [...document.querySelectorAll('input')].some(e => e.value === o)",
            arg=[label, option], timeout=60_000)

    def edit(self, button: str) -> int:
        """Clicks an edit button (Delete, Undo...) and waits for the next "Saved"."""
        before = self.saved_serial()
        self.button(button)
        return self.wait_saved(before)

    def wait_saved(self, before: int, timeout: float = 60.0) -> int:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            now = self.saved_serial()
            if now > before:
                return now
            time.sleep(0.05)
        raise TimeoutError(f"no 'Saved' after #{before}: {self.text()[-400:]}")

    # ------------------------------------------------------------------ the canvas

    def _canvas_click(self, x: float, y: float) -> tuple[float, float] | None:
        """Clicks at page ``(x, y)`` in Pick mode; returns the pixel the panel reports."""
        found = _PICKED.findall(self.text())
        before = int(found[-1][0]) if found else 0
        self.page.mouse.click(x, y)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            found = _PICKED.findall(self.text())
            if found and int(found[-1][0]) > before:
                return float(found[-1][1]), float(found[-1][2])
            time.sleep(0.05)
        return None  # the click missed the image

    def calibrate(self) -> tuple[float, float, float, float]:
        """Measures the canvas-to-pixel map with two Pick clicks (selection may change)."""
        box = self.page.locator("canvas").first.bounding_box()
        points = []
        time.sleep(0.5)  # the camera settles on the image
        for fx, fy in ((0.12, 0.25), (0.55, 0.72), (0.2, 0.6), (0.5, 0.3)):
            self.button("Pick object")
            x, y = box["x"] + fx * box["width"], box["y"] + fy * box["height"]
            uv = self._canvas_click(x, y)
            if uv is not None:
                points.append((x, y, *uv))
            if len(points) == 2:
                break
        if len(points) < 2:
            raise RuntimeError("could not find the image on the canvas")
        (x0, y0, u0, v0), (x1, y1, u1, v1) = points
        a, c = (u1 - u0) / (x1 - x0), (v1 - v0) / (y1 - y0)
        self.map = (a, u0 - a * x0, c, v0 - c * y0)
        self.button("Place")
        return self.map

    def at(self, u: float, v: float) -> tuple[float, float]:
        """Page position of image pixel ``(u, v)``."""
        a, b, c, d = self.map or self.calibrate()
        return (u - b) / a, (v - d) / c

    def click_pixel(self, u: float, v: float) -> None:
        self.page.mouse.click(*self.at(u, v))

    def place(self, u: float, v: float) -> int:
        """Clicks pixel ``(u, v)`` in Place mode; returns the serial of its "Saved"."""
        before = self.saved_serial()
        self.click_pixel(u, v)
        return self.wait_saved(before)

    def close(self) -> None:
        self.page.close()


def cadon_label() -> list[str]:
    """The ``cadon-label`` command of this interpreter's environment."""
    exe = Path(sys.executable).parent / "cadon-label"
    if exe.exists():
        return [str(exe)]
    return [sys.executable, "-c", "from cadon_viz.cli import label_main; label_main()"]


class Server:
    """``cadon-label serve`` in a subprocess (so that it can be SIGKILLed)."""

    def __init__(self, dataset: Path, schema: Path, out: Path, port: int | None = None,
                 annotator: str = "tester", kinds: str = "all"):
        self.port = port or free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log = Path(tempfile.gettempdir()) / f"cadon_label_serve_{self.port}.log"
        cmd = [*cadon_label(), "serve", str(dataset), "--schema", str(schema), "--out",
               str(out), "--port", str(self.port), "--annotator", annotator, "--kinds", kinds]
        self._log = open(self.log, "ab")
        self.proc = subprocess.Popen(cmd, stdout=self._log, stderr=subprocess.STDOUT,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1"})
        deadline = time.monotonic() + 180  # imports torch and viser; slow on a busy machine
        while b"cadon-label serving" not in self.log.read_bytes():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"server did not start: {self.log.read_text()}")
            time.sleep(0.1)

    def kill(self) -> None:
        """SIGKILL: no clean-up of any kind runs in the server."""
        os.kill(self.proc.pid, signal.SIGKILL)
        self.proc.wait(10)
        self._log.close()

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.kill()
        if not self._log.closed:
            self._log.close()
