"""`deixis certs`: the router's certificate follows the names it must carry, the CA's key lies apart, keys have
the owners compose gives them, and a router certificate that does not name the address dialled is reported as
that (not as "is the router running?")."""

from __future__ import annotations

import os
import stat

import pytest

from deixis_runtime import BusConfig, BusUnreachable
from deixis_runtime.certs import ca_key, make_certs, router_names
from deixis_runtime.router import Router
from deixis_runtime.session import open_session
from deixis_runtime.testing import free_port


def test_the_router_certificate_is_made_anew_when_its_names_change(tmp_path):
    make_certs(tmp_path, ["fields"], ["router", "localhost"])
    fields_before = (tmp_path / "fields.pem").read_bytes()
    assert router_names(tmp_path / "router.pem") == {"router", "localhost"}
    assert make_certs(tmp_path, ["fields"], ["router", "localhost"]) == []  # the same names: kept
    written = make_certs(tmp_path, ["fields"], ["router", "localhost", "192.168.1.10"])
    assert written == [tmp_path / "router.pem"]
    assert router_names(tmp_path / "router.pem") == {"router", "localhost", "192.168.1.10"}
    assert (tmp_path / "fields.pem").read_bytes() == fields_before  # the same CA: the other leaves stay good


def test_the_ca_key_lies_apart_and_an_old_folder_is_moved_to_that_layout(tmp_path):
    make_certs(tmp_path, ["fields"])
    assert not (tmp_path / "ca.key").exists() and ca_key(tmp_path).is_file()
    assert stat.S_IMODE(os.stat(ca_key(tmp_path).parent).st_mode) == 0o700
    assert not list(tmp_path.glob("*.srl"))  # the serial file too
    ca_key(tmp_path).replace(tmp_path / "ca.key")  # the layout before
    ca_before = (tmp_path / "ca.pem").read_bytes()
    make_certs(tmp_path, ["fields"])
    assert ca_key(tmp_path).is_file() and not (tmp_path / "ca.key").exists()
    assert (tmp_path / "ca.pem").read_bytes() == ca_before  # kept, not a new CA


@pytest.mark.skipif(os.geteuid() != 0, reason="chown to another user needs root")
def test_keys_get_the_owners_compose_asks_for(tmp_path):
    make_certs(tmp_path, ["fields"], owner="10001:10001", operator_owner="4242:4243")
    assert (os.stat(tmp_path / "fields.key").st_uid, os.stat(tmp_path / "router.key").st_gid) == (10001, 10001)
    assert (os.stat(tmp_path / "operator.key").st_uid, os.stat(tmp_path / "operator.key").st_gid) == (4242, 4243)
    assert all(stat.S_IMODE(os.stat(k).st_mode) == 0o600 for k in tmp_path.glob("*.key"))


def test_a_router_certificate_without_the_dialled_address_is_reported_as_such(tmp_path):
    make_certs(tmp_path, ["fields"], ["router"])  # not 127.0.0.1
    port = free_port()
    router = Router((f"tls/127.0.0.1:{port}",), certs_dir=str(tmp_path))
    try:
        cfg = BusConfig(connect=(f"tls/127.0.0.1:{port}",), connect_timeout_s=2.0, secure=True,
                        certs_dir=str(tmp_path), identity="operator")
        with pytest.raises(BusUnreachable, match=r"does not name '127\.0\.0\.1'.*--router-hosts 127\.0\.0\.1"):
            open_session(cfg, "operator")
    finally:
        router.close()
