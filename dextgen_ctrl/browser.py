"""Headless Chromium: load a page, wait for its 3D canvas, take a screenshot and read the page.

Used by ``dextgen view --screenshot`` (the picture in the README) and by the viewer's test,
so that what a person would see in the browser is checked by a real browser. It drives the
system's Chromium (Debian's ``chromium``; ``make setup`` installs it when missing and it
may) through the DevTools protocol on a loopback port, over the ``websockets`` client that
viser already brings: no browser download, no driver. WebGL runs on SwiftShader (software),
so no GPU or display is needed.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import tempfile
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, TypeVar

from dextgen_common.files import atomic_write_bytes

_T = TypeVar("_T")

__all__ = ["CHROMIUM_NAMES", "PageReport", "find_chromium", "screenshot_page"]

#: the executables looked for on PATH, in this order (DEXTGEN_CHROMIUM names one directly)
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable", "chrome")


def find_chromium() -> str | None:
    """The Chromium executable to use: ``$DEXTGEN_CHROMIUM`` if set, else the first of
    :data:`CHROMIUM_NAMES` on PATH; ``None`` when there is none."""
    override = os.environ.get("DEXTGEN_CHROMIUM")
    if override:
        return shutil.which(override) or (override if os.access(override, os.X_OK) else None)
    return next((p for p in map(shutil.which, CHROMIUM_NAMES) if p), None)


@dataclass
class PageReport:
    """What the page showed at the screenshot: its title, whether it had a ``<canvas>`` of a
    non-zero size, its visible text (``document.body.innerText``, read before ``script`` ran),
    the PNG written and the times taken."""

    title: str
    canvas: bool
    text: str
    png: Path
    #: from Chromium's start to the screenshot, and from the navigation to the page being ready
    seconds: float
    load_seconds: float


class _DevTools:
    """The few DevTools-protocol calls we need, on one page's websocket."""

    def __init__(self, ws_url: str, timeout: float) -> None:
        from websockets.sync.client import connect

        self._ws = connect(ws_url, max_size=64 * 2**20, open_timeout=timeout)
        self._id = 0
        self._timeout = timeout

    def call(self, method: str, **params) -> dict:
        self._id += 1
        self._ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:  # skip the events; answer ours
            msg = json.loads(self._ws.recv(timeout=self._timeout))
            if msg.get("id") == self._id:
                if "error" in msg:
                    raise RuntimeError(f"chromium: {method}: {msg['error']}")
                return msg.get("result", {})

    def evaluate(self, expression: str):
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        return r.get("result", {}).get("value")

    def close(self) -> None:
        self._ws.close()


_CANVAS_UP = "Array.from(document.querySelectorAll('canvas')).some(c => c.width > 0 && c.height > 0)"


def screenshot_page(url: str, out: str | Path, *, width: int = 1280, height: int = 800,
                    ready: Callable[[], bool] | None = None, settle: float = 1.0,
                    timeout: float = 90.0, chromium: str | None = None, script: str | None = None) -> PageReport:
    """Open ``url`` in headless Chromium (a ``width`` x ``height`` window), wait until the page
    has a sized ``<canvas>`` and ``ready()`` (when given: e.g. the server saw the page's camera)
    is true, wait ``settle`` seconds more for the frames to draw, run ``script`` (JavaScript,
    e.g. to hide a notice) and write the screenshot to ``out`` (PNG, atomically); report the page. A ``RuntimeError`` says what did not come
    (no Chromium, no canvas, not ready) within ``timeout`` seconds."""
    t0 = time.monotonic()
    exe = chromium or find_chromium()
    if exe is None:
        raise RuntimeError(f"no Chromium found (looked for {', '.join(CHROMIUM_NAMES)} on PATH and $DEXTGEN_CHROMIUM); "
                           "on Debian/Ubuntu: apt-get install chromium")
    with tempfile.TemporaryDirectory(prefix="dextgen-chromium-") as tmp:
        profile, log_path = Path(tmp) / "profile", Path(tmp) / "chromium.log"
        args = [exe, "--headless", "--remote-debugging-port=0", "--remote-debugging-address=127.0.0.1",
                f"--user-data-dir={profile}", f"--window-size={width},{height}", "--hide-scrollbars",
                "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-first-run",
                "--no-default-browser-check", "--disable-extensions", "--disable-background-networking",
                "--disable-dev-shm-usage", "--mute-audio", "about:blank"]
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            args.insert(1, "--no-sandbox")  # (Chromium refuses to start its sandbox as root)
        log = open(log_path, "wb")  # (a file, not a pipe: Chromium's chatter must not fill and block it)
        proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=log)
        try:
            port = _devtools_port(profile, proc, log_path, t0 + timeout)
            page = _page_socket(port, t0 + timeout)
            dt = _DevTools(page, timeout)
            try:
                dt.call("Page.enable")
                # (the window's size includes headless Chromium's frame: set the page's own)
                dt.call("Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1,
                        mobile=False)
                t_nav = time.monotonic()
                dt.call("Page.navigate", url=url)
                _wait(lambda: dt.evaluate(_CANVAS_UP), t0 + timeout, f"{url}: no <canvas> with a size")
                if ready is not None:
                    _wait(ready, t0 + timeout, f"{url}: the page did not get ready (the server's check)")
                load_seconds = time.monotonic() - t_nav
                time.sleep(settle)
                title = dt.evaluate("document.title") or ""
                text = dt.evaluate("document.body ? document.body.innerText : ''") or ""
                canvas = bool(dt.evaluate(_CANVAS_UP))
                if script:
                    dt.evaluate(script)
                    time.sleep(0.3)
                shot = dt.call("Page.captureScreenshot", format="png")
            finally:
                dt.close()
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            log.close()
    out = Path(out)
    atomic_write_bytes(out, base64.b64decode(shot["data"]))
    return PageReport(title=title, canvas=canvas, text=text, png=out, seconds=time.monotonic() - t0,
                      load_seconds=load_seconds)


def _poll(probe: Callable[[], _T | None], deadline: float, what: str, interval: float) -> _T:
    """The first answer of ``probe()`` that is not ``None``, asked every ``interval`` s; a
    RuntimeError "``what`` before the timeout" once ``deadline`` (``time.monotonic``) has passed."""
    while (answer := probe()) is None:
        if time.monotonic() > deadline:
            raise RuntimeError(f"{what} before the timeout")
        time.sleep(interval)
    return answer


def _wait(check: Callable[[], object], deadline: float, what: str) -> None:
    _poll(lambda: True if check() else None, deadline, what, 0.2)


def _devtools_port(profile: Path, proc: subprocess.Popen, log: Path, deadline: float) -> int:
    """The DevTools port Chromium chose (it writes ``DevToolsActivePort`` in its profile)."""
    f = profile / "DevToolsActivePort"

    def port() -> int | None:
        if proc.poll() is not None:
            err = log.read_bytes().decode(errors="replace")[-800:]
            raise RuntimeError(f"chromium exited with code {proc.returncode} before it listened: {err}")
        try:
            first = f.read_text().split("\n", 1)[0].strip()
            if first:
                return int(first)
        except (FileNotFoundError, ValueError):
            pass
        return None

    return _poll(port, deadline, "chromium did not open its DevTools port", 0.05)


def _page_socket(port: int, deadline: float) -> str:
    """The websocket of Chromium's first page (the ``about:blank`` it opened)."""
    def first_page() -> str | None:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=5) as r:
                pages = [t for t in json.loads(r.read()) if t.get("type") == "page"]
            if pages:
                return pages[0]["webSocketDebuggerUrl"]
        except OSError:
            pass
        return None

    return _poll(first_page, deadline, "chromium showed no page on its DevTools port", 0.1)
