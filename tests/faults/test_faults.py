"""The fault suite: a running `deixis up` judged from a separate plain Zenoh client (deixis_runtime.fault_probe
imports nothing of deixis), through fuzz, SIGKILL of each service and the router, SIGSTOP/SIGCONT, a soak and a
Ctrl-C, quiet and beside CPU hogs. The default run stays short (one system, a 12 s soak); the 10-minute soak and
the whole suite under load are `slow`."""

from __future__ import annotations

import time

import pytest

from deixis_runtime.fault_bench import GOALS, SERVICES, drills, verdict
from deixis_runtime.fault_drills import fuzz, kill_router, kill_service, soak, stop_cont
from deixis_runtime.fault_probe import cpu_hogs, poll, running


@pytest.fixture(scope="module")
def system():
    with running(SERVICES) as (sut, probe):
        yield sut, probe


def test_fuzz_of_every_subscribed_key_is_rejected_counted_and_crashes_nothing(system):
    sut, probe = system
    out = fuzz(sut, probe)
    assert out["died"] == []
    assert out["short"] == {}, out["counted"]
    assert set(out["counted"]) >= {"robot_sim/camera/left", "perception/objects", "features/edges",
                                   "features/flow", "gesture_nets/pointing", "fields/saccade"}
    t0 = time.monotonic()
    assert poll(lambda: probe.fresh_since(t0), 10.0), "the pipeline stopped answering"


@pytest.mark.parametrize("name", SERVICES)
def test_a_sigkilled_service_is_alive_again_within_3_s(system, name):
    sut, probe = system
    out = kill_service(sut, probe, name)
    assert out["liveliness_s"] is not None and out["liveliness_s"] <= GOALS["crash_liveliness_s"], out


def test_a_sigkilled_router_is_back_with_the_pipeline_within_5_s(system):
    sut, probe = system
    out = kill_router(sut, probe, set(SERVICES))
    assert out["pipeline_s"] is not None and out["pipeline_s"] <= GOALS["router_pipeline_s"], out


def test_a_frozen_consumer_answers_again_after_sigcont_in_the_same_process(system):
    sut, probe = system
    out = stop_cont(sut, probe, "gesture_nets")
    assert out["same_process"] and out["answers_s"] is not None and out["answers_s"] < 3.0, out


def test_a_short_soak_keeps_every_process_and_its_memory(system):
    sut, _ = system
    before = sut.children()
    out = soak(sut, 12.0, period_s=2.0, warmup_s=5.0)
    assert sut.children() == before
    grown = {n: p["growth_pct"] for n, p in out["processes"].items() if p["growth_pct"] >= 10.0}
    assert not grown, out  # 12 s is too short to read the 5 %-over-10-minutes goal; a leak still shows


def test_ctrl_c_under_load_stops_everything_within_5_s_without_sigkill():
    with cpu_hogs(8, 120.0), running(("robot_sim", "perception", "features", "gesture_nets", "fields")) as (sut, _):
        out = sut.stop()
    assert out["rc"] == 0 and not out["sigkilled"] and out["shutdown_s"] <= GOALS["shutdown_s"], out


@pytest.mark.slow
@pytest.mark.parametrize("hogs", [0, 8])
def test_every_drill_meets_its_goal_with_a_10_minute_soak(hogs):
    run = drills(hogs, 600.0)
    assert all(verdict(run).values()), run
