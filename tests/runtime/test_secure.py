"""The secured bus on loopback: mutual TLS, the router's access policy by certificate common name, the operator.

Each check says who tried what, and that the router let through exactly what access.py allows.
"""

from __future__ import annotations

import json
import os
import subprocess

import pytest
import zenoh

from deixis_proto import CAMERA, SACCADE, SaccadeCommand, Stamp, encode, info_key
from deixis_runtime import Bus, BusConfig, BusUnreachable, Service
from deixis_runtime.access import access_control, publishes
from deixis_runtime.certs import CertsError, Identity, make_certs
from deixis_runtime.registry import service_names
from deixis_runtime.testing import loopback, wait_for


@pytest.fixture(scope="module")
def certs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("certs")
    make_certs(folder, service_names(include_optional=True))
    return str(folder)


class _Echo(Service):
    name = "fields"


def _saccade(seq: int = 0) -> bytes:
    return encode(SaccadeCommand(stamp=Stamp(seq, 0.0), angle_rad=-0.5, onset_step=1))


def test_certs_have_the_identity_as_common_name_and_keys_are_private(certs, tmp_path):
    with pytest.raises(CertsError, match="deixis certs --out"):
        Identity(tmp_path / "none", "fields").check()
    for name in ("fields", "operator", "router"):
        subject = subprocess.run(["openssl", "x509", "-noout", "-subject", "-in", f"{certs}/{name}.pem"],
                                 capture_output=True, text=True).stdout
        assert subject.replace(" ", "").strip().endswith(f"CN={name}")
        assert os.stat(f"{certs}/{name}.key").st_mode & 0o077 == 0


def test_policy_is_deny_by_default_and_only_fields_may_command_the_eyes():
    acl = access_control(service_names(include_optional=True))
    assert acl["default_permission"] == "deny" and acl["enabled"]
    puts = {r["id"].split(":")[0]: r["key_exprs"] for r in acl["rules"] if r["messages"] == ["put"]}
    assert [n for n, keys in puts.items() if "deixis/attention/saccade" in keys] == ["fields"]
    assert [n for n, keys in puts.items() if "deixis/fields/saccade" in keys] == ["fields"]  # its old key too
    assert sorted(n for n, keys in puts.items() if "deixis/camera/left" in keys) == \
        ["camera", "replay", "robot_sim"]
    assert sorted(puts["replay"]) == sorted(puts["robot_sim"])  # replay stands in for the robot, nothing more
    assert "operator" not in puts
    queries = {r["id"].split(":")[0]: r["key_exprs"] for r in acl["rules"] if r["messages"] == ["query"]}
    assert queries.pop("operator") == ["deixis/**"]
    assert queries and all(keys == [info_key(n)] for n, keys in queries.items()), queries  # healthchecks
    assert publishes("camera") == ("camera/left", "robot_sim/camera/left")  # the old key, for one release


def test_only_fields_moves_the_eyes_and_only_the_operator_queries(certs):
    with loopback(certs_dir=certs) as net:
        sim = net.bus("robot_sim")
        got: list[bytes] = []
        sub = sim.session.declare_subscriber(sim.key(SACCADE), lambda s: got.append(s.payload.to_bytes()))
        fields, perception, operator = net.bus("fields"), net.bus("perception"), net.bus("op", "operator")
        fields.queryable("deixis/fields/params", lambda req: {"ok": True, "req": req})
        wait_for(lambda: operator.query("deixis/fields/params"), 5, interval_s=0.1, what="the params queryable")

        def all_put() -> bool:  # again until routed; each sender's command carries its own seq
            for seq, bus in enumerate((perception, operator, fields)):
                bus.session.put(bus.key(SACCADE), _saccade(seq))
            return bool(got)

        wait_for(all_put, 10, interval_s=0.1, what="the fields' saccade")
        assert got and set(got) == {_saccade(2)}  # perception's and the operator's were dropped at the router
        change = {"set": {"tau": 2.0}}
        assert operator.query("deixis/fields/params", change) == [{"ok": True, "req": change}]
        assert perception.query("deixis/fields/params", change) == []  # never reaches fields
        frames: list[bytes] = []
        sub2 = sim.session.declare_subscriber(sim.key(CAMERA), lambda s: frames.append(b""))
        perception_sub = perception.session.declare_subscriber(perception.key(CAMERA),
                                                              lambda s: frames.append(s.payload.to_bytes()))

        def both_put() -> bool:  # again until routed: a subscriber just declared may not be known to the router yet
            fields.session.put(fields.key(CAMERA), b"not yours")
            sim.session.put(sim.key(CAMERA), b"frame")
            return b"frame" in frames

        wait_for(both_put, 10, interval_s=0.1, what="robot_sim's frame at perception")
        assert b"not yours" not in frames
        for s in (sub, sub2, perception_sub):
            s.undeclare()


def test_unauthenticated_and_plain_clients_are_refused(certs):
    with loopback(certs_dir=certs) as net:
        port = net.endpoint.rsplit(":", 1)[1]
        for endpoint, tls in ((net.endpoint, {"root_ca_certificate": f"{certs}/ca.pem"}),
                              (f"tcp/127.0.0.1:{port}", None)):
            c = zenoh.Config()
            c.insert_json5("mode", '"client"')
            c.insert_json5("connect/endpoints", json.dumps([endpoint]))
            if tls:
                c.insert_json5("transport/link/tls", json.dumps(tls))
            with pytest.raises(zenoh.ZError):
                zenoh.open(c).close()
        cfg = BusConfig(connect=(net.endpoint,), secure=True, certs_dir=certs, identity="stranger",
                        connect_timeout_s=0)
        with pytest.raises(CertsError, match="no certificate for identity 'stranger'"):
            Bus.open(cfg)
        with pytest.raises(BusUnreachable, match="over TLS as 'fields'"):  # our cert, but no router there
            Bus.open(BusConfig(connect=("tcp/127.0.0.1:1",), secure=True, certs_dir=certs, connect_timeout_s=0),
                     "fields")


def test_secure_turns_tcp_endpoints_into_tls():
    cfg = BusConfig(connect=("tcp/10.0.0.1:7447",), secure=True)
    assert cfg.endpoints(cfg.connect) == ("tls/10.0.0.1:7447",)
    with pytest.raises(ValueError, match="cannot carry TLS"):
        BusConfig(connect=("udp/10.0.0.1:7447",), secure=True)


def test_service_runs_secured_and_the_operator_sees_it(certs):
    with loopback(certs_dir=certs) as net:
        svc = _Echo(_Echo.config_cls(bus=net.bus_config), net.bus("fields")).start()
        try:
            operator = net.bus("status", "operator")
            rows = wait_for(lambda: operator.query("deixis/info/*"), 5, interval_s=0.1, what="fields' info")
            assert [r["name"] for r in rows] == ["fields"]
        finally:
            svc.stop()


def test_a_service_s_healthcheck_runs_as_itself_and_sees_only_itself(certs):
    from deixis_runtime.cli import main

    with loopback(certs_dir=certs) as net:
        argv = ["status", "--connect", net.endpoint, "--secure", "--certs", certs, "--timeout-s", "2"]
        assert main([*argv, "--check", "fields", "--identity", "fields"]) == 1  # not started yet
        svc = _Echo(_Echo.config_cls(bus=net.bus_config), net.bus("fields")).start()
        try:
            wait_for(lambda: main([*argv, "--check", "fields", "--identity", "fields"]) == 0, 10, interval_s=0.2,
                     what="fields healthy, checked as fields")
            assert main([*argv, "--check", "fields", "--identity", "perception"]) == 1  # not its own: no answer
            assert main([*argv, "--check", "fields"]) == 0  # the operator may check anyone
        finally:
            svc.stop()


def test_no_identity_can_pose_as_another_service(certs):
    """Liveliness tokens and info queryables of another service's name are refused; one's own pass."""
    with loopback(certs_dir=certs) as net:
        perception, fields, sim = net.bus("perception"), net.bus("fields"), net.bus("robot_sim")
        operator = net.bus("op", "operator")
        tokens = [perception.session.liveliness().declare_token("deixis/alive/fields"),
                  fields.session.liveliness().declare_token("deixis/alive/perception"),
                  sim.session.liveliness().declare_token("deixis/alive/robot_sim")]  # the only one of its own
        perception.queryable("deixis/info/fields", lambda _r: {"name": "fake"})
        fields.queryable("deixis/info/fields", lambda _r: {"name": "fields"})
        rows = wait_for(lambda: operator.query("deixis/info/*"), 5, interval_s=0.1, what="fields' info")
        assert rows == [{"name": "fields"}]

        def alive():
            return [str(r.ok.key_expr) for r in operator.session.liveliness().get("deixis/alive/**", timeout=1.0)
                    if r.ok]

        assert wait_for(alive, 5, interval_s=0.1, what="robot_sim's token") == ["deixis/alive/robot_sim"]
        for t in tokens:
            t.undeclare()


def test_replay_may_feed_the_stages_as_the_robot_does_but_never_move_the_eyes(certs):
    """`deixis replay --secure` joins as the `replay` identity: its frames reach perception, its saccade does
    not reach robot_sim (the router drops it), and it may wait for the fields' acks."""
    with loopback(certs_dir=certs) as net:
        sim, perception, replay = net.bus("robot_sim"), net.bus("perception"), net.bus("rp", "replay")
        frames: list[bytes] = []
        saccades: list[bytes] = []
        subs = [perception.session.declare_subscriber(perception.key(CAMERA),
                                                      lambda s: frames.append(s.payload.to_bytes())),
                sim.session.declare_subscriber(sim.key(SACCADE), lambda s: saccades.append(s.payload.to_bytes()))]

        def put_both() -> bool:
            replay.session.put(replay.key(SACCADE), _saccade(7))
            replay.session.put(replay.key(CAMERA), b"recorded frame")
            return b"recorded frame" in frames

        wait_for(put_both, 10, interval_s=0.1, what="the replayed frame at perception")
        fields = net.bus("fields")  # the control: robot_sim's subscriber is routed, fields' command gets there

        def fields_put() -> bool:
            replay.session.put(replay.key(SACCADE), _saccade(7))
            fields.session.put(fields.key(SACCADE), _saccade(8))
            return _saccade(8) in saccades

        wait_for(fields_put, 10, interval_s=0.1, what="the fields' saccade at robot_sim")
        assert _saccade(7) not in saccades
        for s in subs:
            s.undeclare()
