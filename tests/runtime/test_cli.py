"""`deixis up`, `deixis status`, `deixis service` and `deixis router` as real processes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

from deixis_runtime import Bus, BusConfig
from deixis_runtime.status import live_services
from deixis_runtime.testing import free_port, wait_for

DEIXIS = [sys.executable, "-m", "deixis_runtime.cli"]
SERVICES = ["features", "perception"]


def run(*args: str, timeout: float = 30) -> subprocess.CompletedProcess:
    return subprocess.run([*DEIXIS, *args], capture_output=True, text=True, timeout=timeout)


def test_status_without_a_router_is_a_clear_error():
    r = run("status", "--connect", f"tcp/127.0.0.1:{free_port()}", "--timeout-s", "0.5")
    assert r.returncode == 3 and "cannot reach the Zenoh bus" in r.stderr


def test_service_bad_flag_and_bad_value_exit_2_with_one_line():
    r = run("service", "perception", "--no-such-flag", "1")
    assert r.returncode == 2 and "unrecognized arguments: --no-such-flag" in r.stderr
    r = run("service", "perception", "--bus.mode", "banana")
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1].startswith("deixis perception: bad config: --bus.mode")
    r = run("service", "nope")
    assert r.returncode == 2 and "no service named 'nope'" in r.stderr


def test_up_starts_everything_restarts_a_crash_and_stops_within_5_s():
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    up = subprocess.Popen([*DEIXIS, "up", "--services", ",".join(SERVICES), "--listen", endpoint],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        bus = wait_for(lambda: _try_bus(endpoint), 30, interval_s=0.2, what="the router")
        try:
            rows = wait_for(lambda: _rows(bus, len(SERVICES)), 60, interval_s=0.2, what="both services live")
            assert sorted(r["name"] for r in rows) == SERVICES
            victim = next(r for r in rows if r["name"] == "perception")
            os.kill(victim["pid"], signal.SIGKILL)
            wait_for(lambda: any(r["name"] == "perception" and r["pid"] != victim["pid"] for r in _rows(bus, 2) or []),
                     30, interval_s=0.2, what="perception restarted")
            status = run("status", "--connect", endpoint, "--json")
            assert status.returncode == 0, status.stderr
            assert sorted(r["name"] for r in json.loads(status.stdout)) == SERVICES
        finally:
            bus.close()
        t0 = time.monotonic()
        up.send_signal(signal.SIGTERM)
        up.wait(10)
        assert time.monotonic() - t0 < 5.0
        assert up.returncode == 0
    finally:
        if up.poll() is None:
            os.killpg(up.pid, signal.SIGKILL)
    out = up.stdout.read()
    assert "perception   | " in out and "features     | " in out and "router       | " in out
    assert "restart 1" in out
    assert run("status", "--connect", endpoint, "--timeout-s", "0.5").returncode == 3


def _try_bus(endpoint: str) -> Bus | None:
    try:
        return Bus.open(BusConfig(connect=(endpoint,), connect_timeout_s=0), "test")
    except Exception:
        return None


def _rows(bus: Bus, n: int):
    rows = live_services(bus, timeout_s=0.5)
    return rows if len(rows) >= n and all(r.get("pid") for r in rows) else None
