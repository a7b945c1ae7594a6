"""The service base on a real router: wildcard info queries, and the router's loss and return in the log."""

from __future__ import annotations

import logging

from deixis_runtime import Router, Service
from deixis_runtime.testing import loopback, wait_for


class Alpha(Service):
    name = "alpha"


class Beta(Service):
    name = "beta"


def test_a_wildcard_info_query_is_answered_by_every_service_on_its_own_key():
    with loopback() as net:
        services = [cls(cls.config_cls(bus=net.bus_config), net.bus(cls.name)).start() for cls in (Alpha, Beta)]
        try:
            asker = net.bus("asker")
            replies = wait_for(lambda: (r := asker.query("deixis/info/*", timeout_s=1.0)) and len(r) == 2 and r,
                               10, interval_s=0.1, what="two info replies")
            assert sorted(r["name"] for r in replies) == ["alpha", "beta"]
            keys = sorted(str(r.ok.key_expr) for r in asker.session.get("deixis/info/*", timeout=1.0) if r.ok)
            assert keys == ["deixis/info/alpha", "deixis/info/beta"]
        finally:
            for s in services:
                s.stop()


def test_router_loss_and_reconnection_are_logged(caplog):
    caplog.set_level(logging.INFO, logger="deixis.alpha")
    with loopback() as net:
        svc = Alpha(Alpha.config_cls(bus=net.bus_config), net.bus("alpha")).start()
        try:
            net.router.close()
            wait_for(lambda: "router lost" in caplog.text, 10, interval_s=0.05, what="'router lost' logged")
            net.router = Router((net.endpoint,))
            wait_for(lambda: "router reconnected after" in caplog.text, 20, interval_s=0.05,
                     what="'router reconnected' logged")
        finally:
            svc.stop()
