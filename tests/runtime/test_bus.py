"""A real router and client sessions in-process: typed messages cross, bad ones are counted, tokens come and go."""

from __future__ import annotations

import threading

import pytest

from deixis_proto import CAMERA, EDGES, CameraFrame, EdgeFeatures, Stamp
from deixis_runtime import Bus, BusConfig, BusUnreachable, Service
from deixis_runtime.status import live_services
from deixis_runtime.testing import Recorder, free_port, loopback, running, wait_for


class Counter(Service):
    """A service that counts edge messages: the smallest real service shell."""

    name = "counter"
    subscribes = (CAMERA, EDGES)

    def setup(self) -> None:
        self.seen: list[EdgeFeatures] = []
        self.frames = self.bus.mailbox(CAMERA)
        self.bus.subscribe(EDGES, self.seen.append)


def edges(seq: int) -> EdgeFeatures:
    return EdgeFeatures(stamp=Stamp(seq, seq / 30), values=[0.25] * 196)


def frame(seq: int) -> CameraFrame:
    return CameraFrame(stamp=Stamp(seq, seq / 30), width=4, height=2, encoding="rgb8", data=bytes(24))


def test_typed_message_crosses_the_router():
    with loopback() as net:
        a, b = net.bus("a"), net.bus("b")
        rec = Recorder(b, EDGES)
        pub = a.publisher(EDGES)
        wait_for(lambda: pub.matched, 5, what="subscriber match")
        pub.put(edges(7))
        (got,) = rec.wait(1)
        assert got == edges(7)
        assert a.counters.get("deixis/features/edges", "out") == 1
        assert b.counters.get("deixis/features/edges", "in") == 1


def test_malformed_payload_is_rejected_counted_and_the_service_goes_on(caplog):
    with loopback() as net:
        sender = net.bus("sender")
        with running(Counter, net.bus("counter")) as svc:
            pub = sender.publisher(EDGES)
            wait_for(lambda: pub.matched, 5)
            pub.put(edges(1))
            for junk in (b"\x00\x01garbage", b"", b"\x81\xa1v\x05"):
                sender.session.put("deixis/features/edges", junk)
            pub.put(edges(2))
            wait_for(lambda: len(svc.seen) == 2, 5, what="both good messages")
            key = "deixis/features/edges"
            wait_for(lambda: svc.bus.counters.get(key, "rejected") == 3, 5, what="3 rejections")
            assert [m.stamp.seq for m in svc.seen] == [1, 2]
            assert svc.failed is None
        assert any("rejected" in r.getMessage() and "EdgeFeatures" in r.getMessage() for r in caplog.records)


def test_wrong_type_is_refused_at_the_publisher():
    with loopback() as net:
        pub = net.bus().publisher(EDGES)
        with pytest.raises(TypeError, match="carries EdgeFeatures"):
            pub.put(frame(0))


def test_mailbox_is_newest_only():
    with loopback() as net:
        sender = net.bus("sender")
        with running(Counter, net.bus("counter")) as svc:
            pub = sender.publisher(CAMERA)
            wait_for(lambda: pub.matched, 5)
            for i in range(10):
                pub.put(frame(i))
            key = "deixis/camera/left"
            wait_for(lambda: svc.bus.counters.get(key, "in") == 10, 5)
            assert svc.frames.get(1.0).stamp.seq == 9
            assert svc.frames.get(0.05) is None
            assert svc.bus.counters.get(key, "skipped") == 9


def test_liveliness_token_appears_and_disappears():
    with loopback() as net:
        watcher = net.bus("watcher")
        events: list[tuple[str, str]] = []
        lock = threading.Lock()

        def on_token(sample):
            with lock:
                events.append((str(sample.key_expr), str(sample.kind)))

        watcher.session.liveliness().declare_subscriber("deixis/alive/**", on_token, history=True)
        svc = Counter(Counter.config_cls(bus=net.bus_config), net.bus("counter")).start()
        wait_for(lambda: ("deixis/alive/counter", "SampleKind.PUT") in events, 5, what="token PUT")
        # the token and the info queryable reach a new querier through the router a moment apart: poll
        rows = wait_for(lambda: [r for r in live_services(watcher) if r.get("pid")], 5, what="status row")
        assert [r["name"] for r in rows] == ["counter"] and rows[0]["pid"] > 0
        svc.stop()
        wait_for(lambda: ("deixis/alive/counter", "SampleKind.DELETE") in events, 5, what="token DELETE")
        wait_for(lambda: live_services(watcher) == [], 5, what="no status rows")


def test_queryable_round_trip_and_error_reply():
    with loopback() as net:
        server, client = net.bus("server"), net.bus("client")

        def handler(req):
            if "boom" in req:
                raise ValueError("no such parameter: boom")
            return {"echo": req}

        server.queryable("deixis/test/params", handler)
        wait_for(lambda: client.query("deixis/test/params", {}), 5, what="the queryable to be routed")
        assert client.query("deixis/test/params", {"x": 1}) == [{"echo": {"x": 1}}]
        assert client.query("deixis/test/params", {"boom": 1}) == [{"error": "no such parameter: boom"}]


def test_unreachable_router_is_a_clear_error():
    cfg = BusConfig(connect=(f"tcp/127.0.0.1:{free_port()}",), connect_timeout_s=0.3)
    with pytest.raises(BusUnreachable, match="cannot reach the Zenoh bus"):
        Bus.open(cfg)


def test_rejections_are_logged_rate_limited_but_all_counted(caplog):
    with loopback() as net:
        sender = net.bus("sender")
        with running(Counter, net.bus("counter")) as svc:
            pub = sender.publisher(EDGES)
            wait_for(lambda: pub.matched, 5)
            for _ in range(50):
                sender.session.put("deixis/features/edges", b"\x00junk")
            pub.put(edges(9))
            key = "deixis/features/edges"
            wait_for(lambda: svc.bus.counters.get(key, "rejected") == 50 and svc.seen, 5, what="50 rejections")
    lines = [r for r in caplog.records if "rejected" in r.getMessage()]
    assert 1 <= len(lines) <= 2


def test_covering_expr_is_the_narrowest_over_the_keys():
    from deixis_runtime.bus import covering_expr

    assert covering_expr(["deixis/attention/ack", "deixis/attention/saccade"]) == "deixis/attention/*"
    assert covering_expr(["deixis/attention/ack", "deixis/camera/left"]) == "deixis/**"
    assert covering_expr(["deixis/attention/ack"]) == "deixis/attention/ack"


def test_an_ordered_subscription_delivers_several_topics_in_publication_order():
    """One publisher alternating two topics (as fields does a saccade and its ack): one callback sees them in
    the order they were put, decoded to their own types; a bad payload on one is rejected and counted."""
    from deixis_proto import ACK, SACCADE, SaccadeCommand, StepAck

    with loopback() as net:
        a, b = net.bus("a"), net.bus("b")
        got: list = []
        b.subscribe_ordered((ACK, SACCADE), got.append)
        acks, saccades = a.publisher(ACK), a.publisher(SACCADE)
        wait_for(lambda: acks.matched and saccades.matched, 5, what="subscriber match")
        for n in range(50):
            saccades.put(SaccadeCommand(stamp=Stamp(n, n / 30), angle_rad=-1.0, onset_step=n))
            acks.put(StepAck(stamp=Stamp(n, n / 30), service="fields", model_step=n))
        a.session.put("deixis/attention/ack", b"\x00junk")
        a.session.put("deixis/attention/other", b"not ours")  # under the expression, not a topic asked for
        wait_for(lambda: len(got) == 100 and b.counters.get("deixis/attention/ack", "rejected") == 1, 5,
                 what="every message and the rejection")
        assert [(type(m).__name__, m.stamp.seq) for m in got] == \
            [(kind, n) for n in range(50) for kind in ("SaccadeCommand", "StepAck")]
