"""The secured profile across two hosts: router and robot_sim on host A, the other services on host B, over TLS.

What it shows (each printed, for the record): frames cross from A to B and a saccade comes back from B to A
(a congruent trial in lock-step); a client without a certificate, or over plain TCP, or with a certificate of
another CA, is refused on either host; an authenticated client that is not fields commands a saccade and asks
to set a fields parameter, and robot_sim never receives the command (its counters say so) nor does fields
answer; the operator reads every service's info with one wildcard query and the fields' parameters.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from deixis_runtime.certs import make_certs
from deixis_runtime.registry import service_names
from deixis_runtime.testing import wait_for

pytestmark = pytest.mark.security

PROBE = str(Path(__file__).with_name("probe.py"))
DEIXIS = [sys.executable, "-m", "deixis_runtime.cli"]
SACCADE_KEY = "deixis/fields/saccade"
CAMERA_KEY = "deixis/robot_sim/camera/left"
ON_B = ("perception", "features", "gesture_nets")


def probe(hosts, ns: str, *args: str, timeout_s: float = 30) -> dict:
    r = subprocess.run(hosts.argv(ns, [sys.executable, PROBE, *args]), capture_output=True, text=True,
                       timeout=timeout_s)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def counter(row: dict, key: str, kind: str = "in") -> int:
    return (row.get("counters") or {}).get(key, {}).get(kind, 0)


def test_two_hosts_over_tls(hosts, tmp_path: Path):
    certs = tmp_path / "certs"
    make_certs(certs, service_names(include_optional=True), router_hosts=(hosts.addr_a,))
    other_ca = tmp_path / "other"
    make_certs(other_ca, ["fields"], router_hosts=(hosts.addr_a,))
    endpoint = f"tls/{hosts.addr_a}:7447"
    secure = ["--bus.connect", endpoint, "--bus.secure", "true", "--bus.certs-dir", str(certs)]
    procs: dict[str, subprocess.Popen] = {}

    def start(ns: str, name: str, *extra: str) -> None:
        procs[name] = hosts.spawn(ns, [*DEIXIS, "service", name, *secure, *extra], tmp_path / f"{name}.log")

    def services(ns: str = hosts.b, params: bool = False) -> dict:
        dead = {n: p.returncode for n, p in procs.items() if p.poll() is not None}
        assert not dead, f"exited: {dead}; logs in {tmp_path}: " + _tails(tmp_path, dead)
        out = probe(hosts, ns, "info", "--endpoint", endpoint, "--certs", str(certs), *(["--params"] if params else []))
        return out

    try:
        procs["router"] = hosts.spawn(hosts.a, [*DEIXIS, "router", "--listen", endpoint, "--secure", "--certs",
                                                str(certs)], tmp_path / "router.log")
        start(hosts.a, "robot_sim", "--scenario", "congruent", "--clock", "lockstep", "--lockstep-timeout-s", "1")
        for name in ON_B:
            start(hosts.b, name)

        # Frames cross from A to B: perception and features (on B) count camera frames in.
        def frames_on_b():
            rows = services()["services"]
            return rows if all(counter(rows.get(n, {}), CAMERA_KEY) > 0 for n in ("perception", "features")) else None

        rows = wait_for(frames_on_b, 90, interval_s=0.5, what="camera frames from host A at host B")
        print("frames in at B:", {n: counter(rows[n], CAMERA_KEY) for n in ("perception", "features")})

        # Refused: no certificate, plain TCP, a certificate of another CA; on either host.
        for ns in (hosts.a, hosts.b):
            ca = str(certs / "ca.pem")
            for label, args in {
                "no certificate": ["--ca", ca],
                "plain tcp": [],
                "another CA's certificate": ["--ca", ca, "--cert", str(other_ca / "fields.pem"),
                                             "--key", str(other_ca / "fields.key")],
            }.items():
                ep = endpoint if label != "plain tcp" else f"tcp/{hosts.addr_a}:7447"
                out = probe(hosts, ns, "join", "--endpoint", ep, *args)
                print(f"{ns}: {label}: {out}")
                assert not out["joined"], f"{label} joined from {ns}"
        ok = probe(hosts, hosts.b, "join", "--endpoint", endpoint, "--ca", str(certs / "ca.pem"),
                   "--cert", str(certs / "viewer.pem"), "--key", str(certs / "viewer.key"))
        assert ok["joined"], ok  # the control: the same probe with our CA's certificate gets in

        # An authenticated client that is not fields cannot move the eyes nor set the fields' parameters.
        for ns, who in ((hosts.b, "gesture_nets"), (hosts.a, "operator"), (hosts.b, "viewer")):
            out = probe(hosts, ns, "intrude", "--endpoint", endpoint, "--certs", str(certs), "--identity", who)
            print(f"{who} on {ns} commanded {out['sent']} saccades; params replies: {out['params_replies']}")
            if who != "operator":
                assert out["params_replies"] == 0
        sim = services()["services"]["robot_sim"]
        print("robot_sim after the intruders:", {"saccades in": counter(sim, SACCADE_KEY), "motor": sim["saccades"]})
        assert counter(sim, SACCADE_KEY) == 0 and not any(sim["saccades"].values())

        # The real fields service (on B) closes the loop: a saccade comes back to robot_sim on A.
        start(hosts.b, "fields")

        def saccade_at_a():
            rows = services()["services"]
            sim = rows.get("robot_sim", {})
            return rows if counter(sim, SACCADE_KEY) > 0 and any(sim.get("saccades", {}).values()) else None

        rows = wait_for(saccade_at_a, 90, interval_s=0.5, what="a saccade from fields (B) at robot_sim (A)")
        sim = rows["robot_sim"]
        print("robot_sim after fields:", {"saccades in": counter(sim, SACCADE_KEY), "motor": sim["saccades"],
                                          "trial": sim["trial"]})
        out = services(hosts.a, params=True)
        print("operator sees", sorted(out["services"]), "and", out["params_replies"], "params reply")
        assert set(out["services"]) >= {"robot_sim", "fields", *ON_B} and out["params_replies"] == 1
    finally:
        for p in reversed(list(procs.values())):
            if p.poll() is None:
                p.terminate()
        for p in procs.values():
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def _tails(folder: Path, names) -> str:
    return " | ".join(f"{n}: {(folder / f'{n}.log').read_text(errors='replace')[-600:]}" for n in names)
