"""`deixis up`, `deixis status`, `deixis service` and `deixis router` as real processes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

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


def test_up_refuses_a_port_another_router_holds():
    from deixis_runtime import Router

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with Router((endpoint,)):
        r = run("up", "--services", "perception", "--listen", endpoint, timeout=30)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "is already taken" in lines[0] and "--no-router" in lines[0]


def test_malformed_endpoints_are_one_line_errors():
    r = run("up", "--listen", "127.0.0.1:7613")
    assert r.returncode == 2 and r.stderr.strip() == (
        "deixis up: --listen: '127.0.0.1:7613' is not an endpoint like tcp/127.0.0.1:7447")
    r = run("status", "--connect", "127.0.0.1:7612")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "tcp/127.0.0.1:7447" in r.stderr


def test_up_stops_when_a_service_fails_on_its_config_with_that_error_last():
    """A bad setting only the service itself sees (its environment; a file is checked before anything starts)
    stops that service, and it is not restarted: it would fail the same way. `deixis up` stops too (the other
    service, fine, included), exits 2, and the service's own error line is the last thing it prints."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    env = {**os.environ, "DEIXIS_PERCEPTION_MIN_AREA_PX": "banana"}
    up = subprocess.Popen([*DEIXIS, "up", "--services", "perception,features", "--listen", endpoint], env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        assert up.wait(60) == 2
    finally:
        if up.poll() is None:
            os.killpg(up.pid, signal.SIGKILL)
    out, err = up.stdout.read(), up.stderr.read()
    assert "DEIXIS_PERCEPTION_MIN_AREA_PX" in out and "not restarting it" in err and "restart 1" not in out + err
    last = err.strip().splitlines()[-1]
    assert last.startswith("deixis up: perception stopped on a configuration error: deixis perception: bad config:")
    assert "DEIXIS_PERCEPTION_MIN_AREA_PX" in last


@pytest.mark.parametrize(("text", "line"), [
    ('[bus]\nlease_ms = 2000\n[robot_sm]\nscenario = "two_objects"\n',
     "unknown table [robot_sm]; did you mean [robot_sim]? (known: [bus], [camera], [features]"),
    ('[viewer]\ngrpc_port = 9876\n[perception]\nno_such_key = 1\n',
     "unknown key 'no_such_key' in [perception] (known to perception: bus.certs_dir"),
    ('[bus]\nleese_ms = 1\n', "unknown key 'bus.leese_ms' in [bus]; did you mean 'bus.lease_ms'?"),
    ('[fields.bus]\nlease_ms = "x"\n', "bus.lease_ms in [fields.bus]: not an integer: 'x'"),
    ('[camera]\nno_such_key = 1\n', "unknown key 'no_such_key' in [camera]"),  # a table of a service not started
])
def test_up_refuses_an_unknown_table_or_key_in_its_config_before_anything_starts(tmp_path, text, line):
    """Every service's table is checked against its settings up front: one line, exit 2, and no router, no
    service, not even the certificates of --secure were made (they are the first thing a start writes)."""
    f = tmp_path / "deixis.toml"
    f.write_text(text)
    certs = tmp_path / "certs"
    r = run("up", "--services", "perception,features", "--listen", f"tcp/127.0.0.1:{free_port()}",
            "--config", str(f), "--secure", "--certs", str(certs), timeout=60)
    assert r.returncode == 2, r.stderr
    assert r.stderr.splitlines() == [r.stderr.strip()] and r.stderr.startswith(f"deixis up: config file {f}: ")
    assert line in r.stderr and "Traceback" not in r.stderr
    assert r.stdout == "" and not certs.exists()


def test_a_service_refuses_an_unknown_table_of_its_config_file(tmp_path):
    f = tmp_path / "deixis.toml"
    f.write_text('[perceptoin]\nobjects = "red"\n')
    r = run("service", "perception", "--config", str(f))
    assert r.returncode == 2 and r.stderr.strip() == (
        f"deixis perception: bad config: config file {f}: unknown table [perceptoin]; did you mean [perception]? "
        "(known: [bus], [camera], [features], [fields], [gesture_nets], [perception], [robot_sim], [viewer])")


def test_up_secure_makes_certs_and_runs_every_service_over_tls(tmp_path):
    certs = tmp_path / "certs"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    up = subprocess.Popen([*DEIXIS, "up", "--secure", "--certs", str(certs), "--services", "perception",
                           "--listen", endpoint], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          start_new_session=True)
    try:
        tls = endpoint.replace("tcp/", "tls/")

        def listed():
            r = run("status", "--connect", tls, "--secure", "--certs", str(certs), "--json", "--timeout-s", "1")
            return r.returncode == 0 and [row["name"] for row in json.loads(r.stdout)] == ["perception"]

        wait_for(listed, 60, interval_s=0.5, what="perception live over TLS")
        assert run("status", "--connect", endpoint, "--timeout-s", "0.5").returncode == 3  # no plain TCP
        up.send_signal(signal.SIGTERM)
        assert up.wait(10) == 0
    finally:
        if up.poll() is None:
            os.killpg(up.pid, signal.SIGKILL)
    out = up.stdout.read()
    assert "over TLS with mutual auth and access control" in out and (certs / "operator.pem").is_file()


def test_joining_another_router_secured_needs_that_ca_s_certificates(tmp_path):
    r = run("up", "--no-router", "--secure", "--certs", str(tmp_path / "none"), "--services", "perception")
    assert r.returncode == 2 and "no certificate for perception" in r.stderr and not (tmp_path / "none").exists()


def test_service_help_lists_the_services():
    r = run("service", "--help")
    assert r.returncode == 0 and "perception" in r.stdout and "robot_sim" in r.stdout
    assert run("service").returncode == 2


def test_certs_makes_a_ca_and_one_certificate_per_identity_and_keeps_them(tmp_path):
    out = tmp_path / "certs"
    r = run("certs", "--out", str(out), "--router-hosts", "10.231.0.1,robot-a")
    assert r.returncode == 0, r.stderr
    names = {p.stem for p in out.glob("*.pem")}
    assert names >= {"ca", "router", "operator", "robot_sim", "perception", "features", "gesture_nets", "fields",
                     "viewer", "camera"}
    san = subprocess.run(["openssl", "x509", "-noout", "-ext", "subjectAltName", "-in", str(out / "router.pem")],
                         capture_output=True, text=True).stdout
    assert "IP Address:10.231.0.1" in san and "DNS:robot-a" in san
    before = (out / "fields.pem").read_bytes()
    r = run("certs", "--out", str(out))
    assert "all already there" in r.stdout and (out / "fields.pem").read_bytes() == before
    policy = run("certs", "--policy").stdout
    movers = [ln.split()[0] for ln in policy.splitlines() if "deixis/attention/saccade" in ln and " put " in ln]
    assert movers == ["fields"]
