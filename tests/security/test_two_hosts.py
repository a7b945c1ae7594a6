"""The secured profile across two hosts: router and robot_sim on host A, the other services on host B, over TLS.

Each host runs `deixis up` as docs/secure-deploy.md says to on two real machines (B with --no-router).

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
from processes import stop_all

from deixis_runtime.certs import make_certs
from deixis_runtime.registry import service_names
from deixis_runtime.testing import wait_for

pytestmark = pytest.mark.security

PROBE = str(Path(__file__).with_name("probe.py"))
DEIXIS = [sys.executable, "-m", "deixis_runtime.cli"]
SACCADE_KEY = "deixis/attention/saccade"
CAMERA_KEY = "deixis/camera/left"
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
    config = tmp_path / "deixis.toml"  # one file for both hosts: each service reads [bus] and its own table
    config.write_text('[bus]\nsecure = true\n[robot_sim]\nscenario = "congruent"\nclock = "lockstep"\n'
                      'lockstep_timeout_s = 1.0\n')
    procs: dict[str, subprocess.Popen] = {}

    def up(ns: str, label: str, services: str, *extra: str) -> None:
        """`deixis up` on a host, exactly as docs/secure-deploy.md runs it on a real machine."""
        procs[label] = hosts.spawn(ns, [*DEIXIS, "up", "--config", str(config), "--certs", str(certs), "--listen",
                                        f"tcp/{hosts.addr_a}:7447", "--services", services, *extra],
                                   tmp_path / f"{label}.log")

    def alive() -> bool:
        dead = {n: p.returncode for n, p in procs.items() if p.poll() is not None}
        assert not dead, f"exited: {dead}; logs in {tmp_path}: " + _tails(tmp_path, dead)
        return True

    def services(ns: str = hosts.b, params: bool = False) -> dict:
        alive()
        flags = ["--params"] if params else []
        return probe(hosts, ns, "info", "--endpoint", endpoint, "--certs", str(certs), *flags)

    try:
        up(hosts.a, "host_a", "robot_sim")
        wait_for(lambda: alive() and "listening on" in (tmp_path / "host_a.log").read_text(), 60,
                 interval_s=0.2, what="the router on host A")
        up(hosts.b, "host_b", ",".join(ON_B), "--no-router")

        # Frames cross from A to B: perception and features (on B) count camera frames in.
        def frames_on_b():
            rows = services()["services"]
            return rows if all(counter(rows.get(n, {}), CAMERA_KEY) > 0 for n in ("perception", "features")) else None

        rows = wait_for(frames_on_b, 90, interval_s=0.5, what="camera frames from host A at host B")
        print("frames in at B:", {n: counter(rows[n], CAMERA_KEY) for n in ("perception", "features")})

        # Refused on either host: no certificate, plain TCP, a certificate of another CA. The control: the same
        # probe with our CA's certificate gets in.
        for ns in (hosts.a, hosts.b):
            out = probe(hosts, ns, "join", "--endpoint", endpoint, "--certs", str(certs), "--other-certs",
                        str(other_ca), "--identity", "viewer")
            for label, result in out.items():
                print(f"{ns}: {label}: {result}")
            assert out.pop("our certificate")["joined"]
            assert not any(r["joined"] for r in out.values()), out

        # An authenticated client that is not fields cannot move the eyes nor set the fields' parameters.
        out = probe(hosts, hosts.b, "intrude", "--endpoint", endpoint, "--certs", str(certs), "--identity",
                    "gesture_nets,viewer,operator")
        for who, result in out.items():
            print(f"{who} commanded {result['sent']} saccades; params replies: {result['params_replies']}")
        assert out["gesture_nets"]["params_replies"] == out["viewer"]["params_replies"] == 0
        sim = services()["services"]["robot_sim"]
        print("robot_sim after the intruders:", {"saccades in": counter(sim, SACCADE_KEY), "motor": sim["saccades"]})
        assert counter(sim, SACCADE_KEY) == 0 and not any(sim["saccades"].values())

        # The real fields service (on B) closes the loop: a saccade comes back to robot_sim on A.
        up(hosts.b, "host_b_fields", "fields", "--no-router")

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
        stop_all(list(procs.values()), 10)


def _tails(folder: Path, names) -> str:
    return " | ".join(f"{n}: {(folder / f'{n}.log').read_text(errors='replace')[-600:]}" for n in names)
