"""Headless Chromium over the DevTools protocol: open a page, wait for it to settle, take a screenshot.

Why not `chromium --screenshot`: it fires before Rerun's WASM viewer has compiled. Used by the viewer's browser
test and by its soak (`python -m deixis_lab.viewer_soak`, which saves the page every `--every-s`), so a run on a
headless machine shows what the web viewer shows.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import itertools
import json
import shutil
import socket
import subprocess
import tempfile
import time
import urllib.request
from collections import deque
from collections.abc import Callable, Iterator
from pathlib import Path

FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
    "--disable-sync", "--no-first-run", "--disable-quic", "--enable-unsafe-swiftshader",
)  # and --window-size, from chromium(window=): the window, not the emulated viewport, is what SwiftShader paints


def chromium_path() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _cdp(ws_url: str, url: str, settle_s: float,
               ready: Callable[[bytes], bool] | None = None, every_s: float = 1.0) -> tuple[bytes, list[str]]:
    import websockets

    ids = itertools.count(1)
    head: list[str] = []  # the app's start-up lines, then only the newest: Rerun logs a lot over a long session
    console: deque[str] = deque(maxlen=2000)
    async with websockets.connect(ws_url, max_size=64 * 2**20, ping_interval=None) as ws:

        async def call(method: str, **params) -> dict:
            my_id = next(ids)
            await ws.send(json.dumps({"id": my_id, "method": method, "params": params}))
            while True:
                msg = json.loads(await ws.recv())
                if msg.get("method") == "Runtime.consoleAPICalled":
                    line = " ".join(str(a.get("value", "")) for a in msg["params"]["args"])
                    (head if len(head) < 500 else console).append(line)
                if msg.get("id") == my_id:
                    return msg.get("result", {})

        await call("Runtime.enable")
        await call("Page.enable")
        await call("Emulation.setDeviceMetricsOverride", width=1600, height=1000, deviceScaleFactor=1, mobile=False)
        await call("Page.navigate", url=url)
        deadline = time.monotonic() + settle_s
        while True:
            await asyncio.sleep(0.5)  # no Runtime.evaluate ping: a busy WASM main thread would hold it for minutes
            done = time.monotonic() >= deadline
            if ready is not None or done:
                png = base64.b64decode((await call("Page.captureScreenshot", format="png"))["data"])
                if done or (ready is not None and ready(png)):
                    return png, head + list(console)
                await asyncio.sleep(every_s)


@contextlib.contextmanager
def chromium(window: tuple[int, int] = (1600, 1000)) -> Iterator[tuple[subprocess.Popen, str]]:
    """A headless Chromium with a `window` (width, height) page: (the process, the page's DevTools websocket URL).

    Why the window and not only Emulation.setDeviceMetricsOverride: the GPU process paints the window in software
    (SwiftShader), and that sets the page's frame rate: the viewer's page drew 0.4-0.7 frames/s in a 1600x1000
    window and 2.6-3.2 in an 800x500 one (2 cores); an 800x500 viewport emulated in a 1600x1000 window still fell
    minutes behind.
    """
    exe = chromium_path()
    if exe is None:
        raise FileNotFoundError("chromium not found (Debian: apt-get install chromium)")
    port = _free_port()
    with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:  # Chromium helpers may linger
        proc = subprocess.Popen(
            [exe, *FLAGS, f"--window-size={window[0]},{window[1]}", f"--user-data-dir={profile}",
             f"--remote-debugging-port={port}", "--remote-debugging-address=127.0.0.1", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
        try:
            deadline = time.monotonic() + 20
            ws_url = None
            while ws_url is None:
                try:
                    with urllib.request.urlopen(f"http://127.0.0.1:{port}/json", timeout=1) as r:
                        pages = [p for p in json.load(r) if p.get("type") == "page"]
                        ws_url = pages[0]["webSocketDebuggerUrl"] if pages else None
                except OSError:
                    pass
                if ws_url is None:
                    if time.monotonic() > deadline:
                        raise TimeoutError("chromium's DevTools endpoint did not come up")
                    time.sleep(0.2)
            yield proc, ws_url
        finally:
            proc.terminate()
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()


def screenshot(url: str, out: Path, settle_s: float = 12.0, timeout_s: float = 60.0,
               ready: Callable[[bytes], bool] | None = None, every_s: float = 1.0) -> list[str]:
    """Load `url` in headless Chromium, wait `settle_s`, write a PNG to `out`; returns console lines.

    With `ready`, a screenshot is taken every ~`every_s` + 0.5 s and the first PNG that `ready` accepts is kept;
    `settle_s` is then the longest wait (a loaded machine compiles Rerun's WASM viewer slower).
    """
    with chromium() as (_proc, ws_url):
        png, console = asyncio.run(asyncio.wait_for(_cdp(ws_url, url, settle_s, ready, every_s), timeout_s))
        out.write_bytes(png)
        return console


def tree_rss_mb(pid: int) -> float:
    """Resident memory of a process and all its descendants (Chromium is a dozen processes), in MB."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            parts = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(parts[1]), []).append(int(stat.parent.name))
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        todo.extend(children.get(p, []))
        try:
            total += int(Path(f"/proc/{p}/statm").read_text().split()[1]) * 4096
        except OSError:
            pass
    return total / 2**20
