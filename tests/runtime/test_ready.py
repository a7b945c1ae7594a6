"""Readiness apart from liveliness: a service's ready token comes only once its warm-up has returned, `deixis
status` shows both, and the healthcheck (`status.check`) fails while a service is alive but not ready."""

from __future__ import annotations

import threading

from deixis_runtime import Service
from deixis_runtime.status import check, format_rows, live_services
from deixis_runtime.testing import loopback, wait_for


class Slow(Service):
    """A service whose warm-up waits for the test (as fields' waits for its engine's first step)."""

    name = "slow"
    go = threading.Event()

    def warm_up(self) -> None:
        self.go.wait(30)


class Broken(Service):
    name = "broken"

    def warm_up(self) -> None:
        raise RuntimeError("no weights")


def _tokens(bus, kind: str) -> list[str]:
    return sorted(str(r.ok.key_expr) for r in bus.session.liveliness().get(f"deixis/{kind}/**", timeout=1.0)
                  if r.ok is not None)


def test_the_ready_token_comes_after_the_warm_up_and_the_healthcheck_waits_for_it():
    Slow.go.clear()
    with loopback() as net:
        svc = Slow(Slow.config_cls(bus=net.bus_config), net.bus("slow")).start()
        try:
            asker = net.bus("asker")
            wait_for(lambda: _tokens(asker, "alive") == ["deixis/alive/slow"], 10, interval_s=0.1,
                     what="slow's alive token")
            rows = live_services(asker)
            assert [(r["name"], r["alive"], r["ready"]) for r in rows] == [("slow", True, False)]
            assert rows[0]["pid"] is not None and rows[0]["ready_after_s"] is None  # it answers its info meanwhile
            assert _tokens(asker, "ready") == [] and not svc.is_ready()
            problem = check(net.bus_config, "slow", 1.0)
            assert problem is not None and "not ready" in problem, problem

            Slow.go.set()
            wait_for(lambda: _tokens(asker, "ready") == ["deixis/ready/slow"], 10, interval_s=0.1,
                     what="slow's ready token")
            rows = live_services(asker)
            assert rows[0]["ready"] and svc.is_ready() and rows[0]["ready_after_s"] >= 0
            assert check(net.bus_config, "slow", 1.0) is None
        finally:
            Slow.go.set()
            svc.stop()
        wait_for(lambda: _tokens(asker, "ready") == [] and _tokens(asker, "alive") == [], 10, interval_s=0.1,
                 what="both tokens gone after the stop")


def test_a_failed_warm_up_never_says_ready():
    with loopback() as net:
        svc = Broken(Broken.config_cls(bus=net.bus_config), net.bus("broken")).start()
        try:
            wait_for(lambda: svc.failed is not None, 10, interval_s=0.05, what="the warm-up's failure")
            assert isinstance(svc.failed, RuntimeError) and not svc.is_ready()
            assert _tokens(net.bus("asker"), "ready") == []
        finally:
            svc.stop()


def test_status_rows_show_alive_and_ready():
    rows = [{"name": "fields", "host": "h", "pid": 7, "since": None, "alive": True, "ready": False},
            {"name": "viewer", "host": "h", "pid": 8, "since": None, "alive": True, "ready": True}]
    lines = format_rows(rows).splitlines()
    assert lines[0].split()[4:6] == ["alive", "ready"]
    assert lines[1].split()[3:6] == ["?", "yes", "no"] and lines[2].split()[3:6] == ["?", "yes", "yes"]


def test_a_warm_spare_prewarms_before_it_waits_and_a_failing_prewarm_does_not_end_it(monkeypatch):
    """`deixis service NAME --standby` runs the class's prewarm (fields: its jitted step) before it blocks on its
    pipe, so that once promoted its warm_up has little left to do; a prewarm that fails leaves the spare waiting."""
    import io
    import sys

    from deixis_runtime import cli, registry

    calls: list[str] = []

    class Spare(Service):
        name = "spare"

        @classmethod
        def prewarm(cls) -> None:
            calls.append("prewarm")
            raise RuntimeError("no model here")

    monkeypatch.setattr(registry, "load_service", lambda name: Spare)
    monkeypatch.setattr(sys, "stdin", io.StringIO(""))  # closed pipe: the spare ends quietly, never told go
    assert cli.main(["service", "spare", "--standby"]) == 0
    assert calls == ["prewarm"]


def test_fields_prewarms_without_a_config_or_a_session():
    from deixis_fields.service.service import FieldsService

    FieldsService.prewarm()  # the default model, one step: the jitted step loaded in this process
