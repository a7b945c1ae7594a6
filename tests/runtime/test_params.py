"""Every service answers the one typed params shape (proto's ParamsRequest / ParamsReply) on its own key."""

from __future__ import annotations

import msgspec

from deixis_proto import ParamsReply, params_key
from deixis_runtime import Service
from deixis_runtime.cli import main
from deixis_runtime.params_service import params_request
from deixis_runtime.testing import loopback, running, wait_for


class Plain(Service):
    name = "plain"


def test_a_service_without_live_parameters_reports_its_settings_and_refuses_a_set(capsys):
    with loopback() as net, running(Plain, net.bus("plain")) as svc:
        client = net.bus("client")
        key = params_key("plain")
        [reply] = wait_for(lambda: client.query(key, {}), 5, what="the params queryable")
        typed = msgspec.convert(reply, ParamsReply)
        assert typed.service == "plain" and typed.params == {"log_level": "INFO"} and typed.live == []
        [refused] = client.query(key, params_request({"log_level": "DEBUG"}))
        assert "log_level" in refused["error"] and refused["changed"] == {}
        [bad] = client.query(key, {"set": {"x": 1}})  # no version: not a ParamsRequest
        assert "error" in bad and "v" in bad["error"]
        assert svc.bus.counters.get(key, "rejected") == 1
        assert main(["params", "plain", "--connect", net.endpoint]) == 0
        assert '"service": "plain"' in capsys.readouterr().out
        assert main(["params", "plain", "log_level=DEBUG", "--connect", net.endpoint]) == 1
        assert main(["params", "nobody", "--connect", net.endpoint, "--timeout-s", "0.5"]) == 3


def test_a_wildcard_params_query_gets_one_reply_per_service():
    with loopback() as net, running(Plain, net.bus("plain")):
        other = type("Other", (Plain,), {"name": "other"})
        with running(other, net.bus("other")):
            client = net.bus("client")
            replies = wait_for(lambda: len(r := client.query("deixis/*/params", {})) == 2 and r, 5)
            assert sorted(r["service"] for r in replies) == ["other", "plain"]
