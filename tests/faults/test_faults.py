"""The fault suite: a running `deixis up` judged from a separate plain Zenoh client (deixis_lab.faults.probe imports
nothing of deixis), through fuzz, SIGKILL of each service and the router, SIGSTOP/SIGCONT, a soak and a Ctrl-C,
quiet and beside CPU hogs. The default run stays short (one system, a 6 s soak, the Ctrl-C last, on that same system
beside 4 hogs) and checks that each thing happens (a killed service or router comes back and the pipeline answers
again, a soak keeps every process, Ctrl-C stops everything), within deadlines that hold at a load of 40 on 2 cores
(DEADLINE_S); how fast (the faults bench's GOALS: back within 3 s, the pipeline within 5 s, memory growth, shutdown
within 5 s) is measured by `deixis bench faults` and asserted only in the slow tier (the 10-minute soak, quiet and
under load)."""

from __future__ import annotations

import os
import time

import pytest

from deixis_lab.faults.bench import SERVICES, drills, verdict
from deixis_lab.faults.drills import fuzz, kill_router, kill_service, soak, stop_cont
from deixis_lab.faults.probe import cpu_hogs, poll, running

DEADLINE_S = 120.0  # for each thing to happen at all; seen at a load of 32-42: a router back in 7.4 s


@pytest.fixture(scope="module")
def system():
    # the spares made 1 s after the start, not 10 (the default, not to slow a start): the drills wait for them
    with running(SERVICES, extra=("--spare-delay-s", "1")) as (sut, probe):
        yield sut, probe


def test_fuzz_of_every_subscribed_key_is_rejected_counted_and_crashes_nothing(system):
    sut, probe = system
    out = fuzz(sut, probe)
    assert out["died"] == []
    assert out["short"] == {}, out["counted"]
    assert set(out["counted"]) >= {"camera/left", "objects", "features/edges",
                                   "features/flow", "pointing", "attention/saccade"}
    t0 = time.monotonic()
    assert poll(lambda: probe.fresh_since(t0), DEADLINE_S), "the pipeline stopped answering"


@pytest.mark.parametrize("name", SERVICES)
def test_a_sigkilled_service_is_alive_again(system, name):
    sut, probe = system
    out = kill_service(sut, probe, name, timeout_s=DEADLINE_S)
    assert out["liveliness_s"] is not None, (out, sut.lines[-40:])


def test_a_sigkilled_router_is_back_with_the_pipeline(system):
    sut, probe = system
    out = kill_router(sut, probe, set(SERVICES), timeout_s=DEADLINE_S)
    assert out["pipeline_s"] is not None, (out, sut.lines[-40:])


def test_a_frozen_consumer_answers_again_after_sigcont_in_the_same_process(system):
    sut, probe = system
    out = stop_cont(sut, probe, "gesture_nets", timeout_s=DEADLINE_S)
    assert out["same_process"] and out["answers_s"] is not None, out


def test_a_short_soak_keeps_every_process(system):
    sut, _ = system
    before = sut.children()
    out = soak(sut, 6.0, period_s=2.0, warmup_s=2.0)
    assert sut.children() == before, out  # memory growth is the 10-minute soak's (slow tier, fault bench)


def test_ctrl_c_under_load_stops_everything(system):
    """Last in the module: it stops the system the others shared (a system of its own cost ~20 s to start)."""
    sut, _ = system
    pids = [sut.proc.pid, *sut.children().values()]
    with cpu_hogs(4, 120.0):
        out = sut.stop(timeout_s=DEADLINE_S)
    assert out["rc"] == 0, out  # how fast, and whether anything needed SIGKILL: the fault bench's shutdown goal
    assert poll(lambda: not any(_exists(p) for p in pids), DEADLINE_S), f"left running: {pids}"


def _exists(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.slow
@pytest.mark.parametrize("hogs", [0, 8])
def test_every_drill_meets_its_goal_with_a_10_minute_soak(hogs):
    run = drills(hogs, 600.0)
    assert all(verdict(run).values()), run
