"""A soak of the live viewer: `deixis up` on private ports, one headless Chromium on its page for a long time,
and every so often the viewer process's memory, the browser's memory, and the browser's lag behind real time.

How the lag is read: the viewer paints the wall clock into the camera image's top rows (`clock_stripe`); a
screenshot decoded at time t shows the clock of the newest frame the browser drew, so t minus that clock is how
far the page is behind (it includes the camera's own 0.25 s between images). Run it with
`python -m deixis_lab.viewer_soak --seconds 600 --out out/soak`; tests/viewer runs 3 minutes of it under `-m slow`.
`--window` sizes the Chromium window itself (what the software GPU process paints, so the page's frame rate) and
`--flush-tick` the viewer's Rerun batcher flush (the chunks per second the page must ingest); docs/results/viewer-lag.md
says why both decide the lag. `--set KEY=VALUE` sets any viewer setting for the run (`--set live=false`: the
full-history page). What goes to the page is measured at the viewer's Rerun server child: the bytes it reads (from
the viewer's SDK) and sends (to the page) per second, from its TCP connections' counters (`ss -ti`).
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from deixis_lab.browser import _free_port, chromium, tree_rss_mb
from deixis_runtime.frames import pixel_size
from deixis_viewer.scene import read_clock

CODE_SPAN = 1 << 14  # tenths of a second before the stripe's clock wraps


def _viewer_pid(parent: int) -> int | None:
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            argv = cmdline.read_bytes().split(b"\0")
            ppid = int((cmdline.parent / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        if ppid == parent and b"service" in argv and b"viewer" in argv:
            return int(cmdline.parent.name)
    return None


def _traffic(port: int) -> tuple[int, int] | None:
    """(bytes received, bytes sent) so far by the server on `port` over its open TCP connections (`ss -ti`): what
    the viewer's SDK sent it and what it sent the page (the SDK gets little back, the page sends little)."""
    try:
        out = subprocess.run(["ss", "-tinH", "state", "established", f"( sport = :{port} )"], capture_output=True,
                             text=True, timeout=10, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    got = sent = 0
    for word in out.split():
        key, _, value = word.partition(":")
        if key == "bytes_received" and value.isdigit():
            got += int(value)
        elif key == "bytes_sent" and value.isdigit():
            sent += int(value)
    return got, sent


def _listening(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


async def _watch(ws_url: str, url: str, seconds: float, every_s: float, out: Path, browser_pid: int,
                 viewer_pid: int, window: tuple[int, int] = (1600, 1000),
                 grpc_port: int | None = None) -> list[dict[str, Any]]:
    import websockets

    rows: list[dict[str, Any]] = []
    async with websockets.connect(ws_url, max_size=64 * 2**20, ping_interval=None) as ws:
        ids = iter(range(1, 10**9))

        async def call(method: str, **params: Any) -> dict:
            my_id = next(ids)
            await ws.send(json.dumps({"id": my_id, "method": method, "params": params}))
            while True:
                msg = json.loads(await ws.recv())
                if msg.get("id") == my_id:
                    return msg.get("result", {})

        await call("Emulation.setDeviceMetricsOverride", width=window[0], height=window[1], deviceScaleFactor=1,
                   mobile=False)
        await call("Page.navigate", url=url)
        t0 = time.monotonic()
        saved = set()
        io_before, io_t = (None if grpc_port is None else _traffic(grpc_port)), t0
        while (elapsed := time.monotonic() - t0) < seconds:
            await asyncio.sleep(every_s if elapsed > 25 else 5.0)  # the sampling period of the soak
            try:  # a starved page may not paint for minutes: the run still ends near its time, the stall noted
                shot = await asyncio.wait_for(call("Page.captureScreenshot", format="png"),
                                              max(30.0, seconds - (time.monotonic() - t0) + 30.0))
            except TimeoutError:
                rows.append({"t_s": round(time.monotonic() - t0, 1), "lag_s": None, "stalled": True,
                             "browser_mb": round(tree_rss_mb(browser_pid)), "viewer_mb": round(tree_rss_mb(viewer_pid)),
                             "load1": round(os.getloadavg()[0], 1), "server_in_kb_s": None, "server_out_kb_s": None})
                print(json.dumps(rows[-1]), flush=True)
                break
            png = base64.b64decode(shot["data"])
            now = time.time()
            bgr = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
            if bgr is None:
                raise ValueError("the browser's screenshot does not decode as a PNG")
            rgb = bgr[..., ::-1]
            code = read_clock(rgb)
            lag = ((int(now * 10) - code) % CODE_SPAN) / 10 if code is not None else None
            elapsed = time.monotonic() - t0
            io_now, io_now_t = (None if grpc_port is None else _traffic(grpc_port)), time.monotonic()
            rates: tuple[float | None, ...] = (None, None)
            if io_before is not None and io_now is not None and io_now_t > io_t:
                rates = tuple(round((b - a) / (io_now_t - io_t) / 1e3, 1) for a, b in zip(io_before, io_now,
                                                                                             strict=True))
            io_before, io_t = io_now, io_now_t
            rows.append({"t_s": round(elapsed, 1), "lag_s": lag, "browser_mb": round(tree_rss_mb(browser_pid)),
                         "viewer_mb": round(tree_rss_mb(viewer_pid)), "load1": round(os.getloadavg()[0], 1),
                         "server_in_kb_s": rates[0], "server_out_kb_s": rates[1]})
            print(json.dumps(rows[-1]), flush=True)
            for mark in (20, 60, 180, 600):
                if elapsed >= mark and mark not in saved:
                    saved.add(mark)
                    (out / f"viewer_{mark}s.png").write_bytes(png)
            (out / "viewer_last.png").write_bytes(png)
    return rows


def soak(seconds: float, out: Path, every_s: float = 15.0, window: tuple[int, int] = (1600, 1000),
         flush_tick_s: float | None = None, settings: dict[str, str] | None = None) -> dict[str, Any]:
    """`flush_tick_s`: the viewer's Rerun batcher flush period (its `flush_tick_s`; None: the setting as it is);
    `settings`: other viewer settings for the run, by name (through deixis up's environment)."""
    out.mkdir(parents=True, exist_ok=True)
    web, grpc, router = _free_port(), _free_port(), _free_port()
    settings = dict(settings or {})
    env = {**os.environ, "DEIXIS_VIEWER_CLOCK_STRIPE": "true",
           **{f"DEIXIS_VIEWER_{k.upper()}": v for k, v in settings.items()}}
    if flush_tick_s is not None:
        env["DEIXIS_VIEWER_FLUSH_TICK_S"] = str(flush_tick_s)
    flush = env.get("DEIXIS_VIEWER_FLUSH_TICK_S")
    exe = str(Path(sys.executable).with_name("deixis"))
    with (out / "up.log").open("wb") as log:
        up = subprocess.Popen([exe, "up", "--listen", f"tcp/127.0.0.1:{router}", "--viewer-web-port", str(web),
                               "--viewer-grpc-port", str(grpc)], stdout=log, stderr=subprocess.STDOUT, env=env)
        try:
            deadline = time.monotonic() + 120
            while not (_listening(web) and _listening(grpc)):
                if up.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"deixis up did not serve the viewer; see {out / 'up.log'}")
                time.sleep(0.5)  # polling the viewer's ports
            viewer = _viewer_pid(up.pid)
            if viewer is None:
                raise RuntimeError("the viewer's process was not found")
            url = f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy"
            with chromium(window) as (proc, ws_url):
                rows = asyncio.run(_watch(ws_url, url, seconds, every_s, out, proc.pid, viewer, window, grpc))
        finally:
            up.send_signal(signal.SIGINT)
            try:
                up.wait(20)
            except subprocess.TimeoutExpired:
                up.kill()
    lags = [r["lag_s"] for r in rows if r["lag_s"] is not None]
    late = rows[len(rows) // 2 :]
    sent = [r["server_out_kb_s"] for r in late if r.get("server_out_kb_s") is not None]
    got = [r["server_in_kb_s"] for r in late if r.get("server_in_kb_s") is not None]
    result = {"seconds": seconds, "window": list(window), "flush_tick_s": float(flush) if flush else None,
              "settings": settings, "viewer_code": os.environ.get("PYTHONPATH") or "this tree",
              "server_out_kb_s_median": float(np.median(sent)) if sent else None,
              "server_in_kb_s_median": float(np.median(got)) if got else None,
              "load1": [rows[0]["load1"], max(r["load1"] for r in rows), rows[-1]["load1"]], "samples": rows,
              "lag_s_median": float(np.median(lags)) if lags else None,
              "lag_s_max": max(lags) if lags else None, "lag_read": f"{len(lags)}/{len(rows)}",
              "viewer_mb": [rows[0]["viewer_mb"], max(r["viewer_mb"] for r in rows), rows[-1]["viewer_mb"]],
              "browser_mb": [rows[0]["browser_mb"], max(r["browser_mb"] for r in rows), rows[-1]["browser_mb"]],
              "late_lag_s_max": max((r["lag_s"] for r in late if r["lag_s"] is not None), default=None)}
    (out / "soak.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def data_rate(sim_s: float = 30.0, fps: float = 30.0) -> dict[str, float]:
    """kB per second of sim time the viewer logs, live against the full history, with no page and no bus traffic:
    its handlers fed a synthetic stream (a camera frame of flat-coloured shapes on a gradient, as the rendered
    scene is, moving a pixel a frame; four fields of 301 samples, a bump and noise; features, pointing, nodes) into
    an in-memory recording, which holds the same encoded chunks the gRPC sink sends the server."""
    import math

    from deixis_proto import CameraFrame, EdgeFeatures, FieldActivation, FlowFeatures, PointingEstimate, Stamp
    from deixis_runtime.testing import loopback
    from deixis_viewer.service import ViewerService

    h, w = 240, 320
    scene = np.zeros((h, w + 40, 3), np.uint8)
    scene[:] = np.linspace(90, 160, w + 40, dtype=np.uint8)[None, :, None]
    scene[150:, :] = (120, 80, 50)  # the table
    cv2.rectangle(scene, (150, 30), (240, 160), (200, 40, 30), -1)  # the person
    cv2.circle(scene, (90, 190), 14, (30, 60, 220), -1)  # the ball
    x = np.linspace(-math.pi, 0, 301)
    rng = np.random.default_rng(0)
    out: dict[str, float] = {}
    with loopback() as net:
        for live in (True, False):
            v = ViewerService(ViewerService.config_cls(bus=net.bus_config, serve=False, live=live,
                                                       clock_stripe=True), net.bus(f"viewer-{live}"))
            v.setup()
            mem = v.rec.memory_recording()
            total = 0
            frames = int(sim_s * fps)
            for i in range(frames):
                st = Stamp(i, i / fps, 1 + int(i / fps) // 10)
                img = np.ascontiguousarray(scene[:, i % 40 : i % 40 + w])
                v._dispatch(CameraFrame(stamp=st, width=w, height=h, encoding="rgb8", data=memoryview(img.tobytes())))
                v._dispatch(EdgeFeatures(stamp=st, values=list(rng.random(196) * 0.05)))
                v._dispatch(FlowFeatures(stamp=st, valid=True, values=list(rng.random(392))))
                u = -5 + 9 * np.exp(-((x + 2.0) ** 2) / 0.05) + rng.normal(0, 1.0, x.size)
                v._dispatch(FieldActivation(stamp=st, step=i * 33, x_min_rad=-math.pi, x_max_rad=0.0, samples=301,
                                            fields={n: u for n in ("p", "ptr", "a", "s")},
                                            nodes={"r": -5.0, "x": 1.0, "g": -2.0}))
                v._dispatch(PointingEstimate(stamp=st, gesture=True, edge_angle_rad=-2.0, edge_strength=0.8,
                                             flow_angle_rad=-2.2, flow_strength=0.5))
                if i % 60 == 59:
                    v.rec.flush()
                    total += len(mem.drain_as_bytes())
            v.rec.flush()
            total += len(mem.drain_as_bytes())
            out["live_kb_per_sim_s" if live else "full_kb_per_sim_s"] = round(total / sim_s / 1e3, 1)
            v.bus.close()
    return out


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = pixel_size(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    if w < 200 or h < 200:
        raise argparse.ArgumentTypeError(f"{text!r}: at least 200x200")
    return w, h


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m deixis_lab.viewer_soak", description=__doc__.split("\n")[0])
    p.add_argument("--seconds", type=float, default=600.0)
    p.add_argument("--every-s", type=float, default=15.0)
    p.add_argument("--out", default="out/soak")
    p.add_argument("--window", default="1600x1000", type=_size,
                   help="the browser window's (and page's) size, WIDTHxHEIGHT pixels")
    p.add_argument("--flush-tick", type=float, default=None, metavar="S",
                   help="the viewer's Rerun batcher flush period in s (its flush_tick_s setting, default 1.0)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings",
                   help="a viewer setting for the run (deixis service viewer --help lists them), e.g. live=false")
    p.add_argument("--data-rate", action="store_true",
                   help="no soak: the kB per second of sim time the viewer logs, live and full history, as JSON")
    a = p.parse_args(argv)
    if a.data_rate:
        print(json.dumps(data_rate()))
        return 0
    settings = {}
    for kv in a.settings:
        key, eq, value = kv.partition("=")
        if not eq or not key:
            p.error(f"--set {kv!r}: KEY=VALUE")
        settings[key] = value
    r = soak(a.seconds, Path(a.out), a.every_s, a.window, a.flush_tick, settings)
    print(json.dumps({k: v for k, v in r.items() if k != "samples"}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
