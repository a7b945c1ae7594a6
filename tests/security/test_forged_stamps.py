"""Stamps cannot hijack a stage: a stamp's run and trial are its publisher's (deixis_runtime.sources), and an
absurd trial jump is refused (proto's SourceRuns).

What was seen before: one camera frame with trial 2**62 from a plain client stalled the fields' acks for good,
and 30 frames from the `replay` identity with a new run made the stages follow it and ignore the robot. Here the
same forgeries, put by clients that import nothing of ours (plain zenoh + msgpack) where the attack is the
outside one, against real services on a real router: the real stream keeps being answered.
"""

from __future__ import annotations

import threading

import msgpack
import pytest
import zenoh

from deixis_perception.service import PerceptionService
from deixis_proto import CAMERA, OBJECTS, CameraFrame, SourceRuns, Stamp, encode, new_run_id
from deixis_runtime.certs import make_certs
from deixis_runtime.registry import service_names
from deixis_runtime.sources import SourceGate
from deixis_runtime.testing import Recorder, loopback, running, wait_for

W, H = 32, 24
DEADLINE_S = 120.0  # for the live loop to answer at all, at a load of 40 on 2 cores (tests/faults)


def _frame(seq: int, trial: int = 0, run: int = 0) -> CameraFrame:
    return CameraFrame(stamp=Stamp(seq, seq / 30, trial, run), width=W, height=H, encoding="rgb8",
                       data=bytes(W * H * 3))


def _forged(real: CameraFrame, **stamp: int) -> bytes:
    """`real`'s payload as plain msgpack, its stamp changed: what an outside client would put."""
    raw = msgpack.unpackb(encode(real))
    raw["stamp"].update(stamp)
    return msgpack.packb(raw)


# --- the rules, alone -------------------------------------------------------------------------------------------

def test_a_trial_jump_is_refused_and_a_new_run_is_followed():
    runs = SourceRuns()
    assert runs.see(5, 0) == "same" and runs.see(5, 1) == "same"
    assert runs.see(5, 2**62) == "jump" and runs.jumps == 1
    assert runs.see(0, 2**62) == "jump"  # a stamp without a run id is judged against the run followed
    assert runs.see(5, 2) == "same"
    assert runs.see(9, 0) == "new" and runs.see(5, 3) == "stale"


def test_a_run_retired_by_a_bogus_one_comes_back_when_it_goes_on_alone():
    runs = SourceRuns(revive_after=5)
    runs.see(5, 0)
    assert runs.see(9, 0) == "new"  # a bogus run got through
    verdicts = [runs.see(5, k) for k in range(1, 6)]
    assert verdicts == ["stale"] * 4 + ["new"] and runs.current == 5


def test_a_stage_that_began_on_anonymous_stamps_starts_afresh_on_the_source_s_run():
    runs = SourceRuns()
    assert runs.see(0, 2**62) == "same"  # nothing to judge it by: the stage's first message
    assert runs.see(7, 0) == "new"


def test_the_gate_follows_the_key_s_own_publisher_over_others_and_a_new_one_once_it_is_gone():
    t = [0.0]
    gate = SourceGate("deixis", hold_s=2.0, clock=lambda: t[0])
    gate.token("robot_sim", "sim1", True)
    gate.token("replay", "rp", True)
    key = "deixis/camera/left"
    assert gate.admit_from(key, "robot_sim", "rp")  # the first heard is followed
    assert gate.admit_from(key, "robot_sim", "sim1")  # the key's own publisher outranks it
    assert not gate.admit_from(key, "robot_sim", "rp")
    assert not gate.admit_from(key, "robot_sim", "")  # a plain client (no source info)
    t[0] = 10.0  # robot_sim silent, but its token lives: still nobody else
    assert not gate.admit_from(key, "robot_sim", "rp") and not gate.admit_from(key, "robot_sim", "")
    gate.token("robot_sim", "sim1", False)  # robot_sim went away: replay may feed the stages
    assert gate.admit_from(key, "robot_sim", "rp")
    gate.token("robot_sim", "sim2", True)  # a new robot_sim
    assert gate.admit_from(key, "robot_sim", "sim2") and not gate.admit_from(key, "robot_sim", "rp")
    info = gate.info()[key]
    assert info["following"] == "robot_sim" and info["switches"] == 3 and info["foreign"] == 5


# --- on a real router -----------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def certs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("certs")
    make_certs(folder, service_names(include_optional=True))
    return str(folder)


def _runs_answered(rec: Recorder) -> set[int]:
    with rec._lock:
        return {m.stamp.run for m in rec.messages}


def test_secured_replay_feeds_no_stage_while_robot_sim_is_live_and_does_once_it_is_gone(certs):
    """The issue's attack: 30 frames from the `replay` identity with a new run, while robot_sim publishes.
    Perception (the real service, secured) answers robot_sim's run only and counts replay's as foreign; once
    robot_sim has left the bus, what replay sends is followed."""
    with loopback(certs_dir=certs) as net:
        sim, replay, tap = net.bus("robot_sim"), net.bus("rp", "replay"), net.bus("tap", "operator")
        rec = Recorder(tap, OBJECTS)
        with running(PerceptionService, net.bus("perception"), width_px=W, height_px=H) as svc:
            cam = sim.publisher(CAMERA)
            wait_for(lambda: cam.matched, 5, what="perception's subscriber")
            real_run, forged_run = new_run_id(), new_run_id()
            seq = [0]

            def real_answered() -> bool:
                seq[0] += 1
                cam.put(_frame(seq[0], 0, real_run))
                return real_run in _runs_answered(rec)

            wait_for(real_answered, 10, interval_s=0.05, what="perception answering robot_sim")
            stop = threading.Event()

            def robot() -> None:  # robot_sim goes on at 20 fps while replay sends
                while not stop.wait(0.05):
                    seq[0] += 1
                    cam.put(_frame(seq[0], 0, real_run))

            thread = threading.Thread(target=robot, daemon=True)
            thread.start()
            try:
                for k in range(30):
                    replay.session.put(replay.key(CAMERA), _forged(_frame(k), run=forged_run))
                    threading.Event().wait(0.02)  # paced: each replayed frame meets the stage, none is skipped
                camera_key = svc.camera_key
                wait_for(lambda: svc.bus.counters.get(camera_key, "foreign") >= 25, 10, what="replay's frames")
                n = len(rec.messages)
                wait_for(lambda: len(rec.messages) > n + 5, 10, what="robot_sim's frames answered after it")
                assert forged_run not in _runs_answered(rec)
            finally:
                stop.set()
                thread.join()
            assert svc.info()["sources"][camera_key]["following"] == "robot_sim"
            sim.close()  # robot_sim leaves the bus: its token goes

            def replay_answered() -> bool:
                replay.session.put(replay.key(CAMERA), _forged(_frame(1), run=forged_run))
                return forged_run in _runs_answered(rec)

            wait_for(replay_answered, 10, interval_s=0.1, what="replay's frames once robot_sim is gone")


def test_a_plain_client_s_forged_frame_does_not_displace_the_robot_s(certs):
    """The plain bus: a client with no source info puts a frame with trial 2**62 (and 30 of a new run) while
    the robot publishes; perception never answers them."""
    with loopback() as net:
        sim, tap = net.bus("robot_sim"), net.bus("tap")
        rec = Recorder(tap, OBJECTS)
        cfg = zenoh.Config()
        cfg.insert_json5("mode", '"client"')
        cfg.insert_json5("connect/endpoints", f'["{net.endpoint}"]')
        cfg.insert_json5("scouting/multicast/enabled", "false")
        with zenoh.open(cfg) as plain, running(PerceptionService, net.bus("perception"), width_px=W,
                                               height_px=H) as svc:
            cam = sim.publisher(CAMERA)
            wait_for(lambda: cam.matched, 5, what="perception's subscriber")
            run = new_run_id()
            seq = [0]

            def answered(n: int) -> bool:
                seq[0] += 1
                cam.put(_frame(seq[0], 0, run))
                return len(rec.messages) >= n

            wait_for(lambda: answered(1), 10, interval_s=0.05, what="perception answering robot_sim")
            plain.put(CAMERA.key(), _forged(_frame(0), trial=2**62, seq=0, run=0))
            for k in range(30):
                plain.put(CAMERA.key(), _forged(_frame(k), run=new_run_id()))
            wait_for(lambda: svc.bus.counters.get(svc.camera_key, "foreign") >= 31, 10, what="the forged frames")
            n = len(rec.messages)
            wait_for(lambda: answered(n + 5), 10, interval_s=0.05, what="robot_sim's frames answered after")
            with rec._lock:
                assert {m.stamp.trial for m in rec.messages} == {0}
                assert {m.stamp.run for m in rec.messages} == {run}


def test_the_live_pipeline_keeps_acknowledging_after_the_forged_stamps():
    """The whole live loop (`deixis up`, plain bus), judged from a plain client: one camera frame with trial
    2**62, seq 0, run 0, one `Objects` with trial 2**62 on perception's key, and 30 frames of a new run. Before,
    the fields' acks stopped for good after the first; now they go on, and each stage counts what it refused."""
    from deixis_lab.faults.probe import poll
    from deixis_lab.faults.probe import running as system_running

    services = ("robot_sim", "perception", "features", "gesture_nets", "fields")
    with system_running(services, extra=("--no-standby",)) as (_system, probe):
        acks: list[dict] = []
        camera: list[bytes] = []
        subs = [probe.session.declare_subscriber("deixis/attention/ack",
                                                 lambda s: acks.append(msgpack.unpackb(s.payload.to_bytes()))),
                probe.session.declare_subscriber("deixis/camera/left",
                                                 lambda s: camera.append(s.payload.to_bytes()) if not camera else 0)]
        try:
            assert poll(lambda: len(acks) >= 10 and camera and "deixis/objects" in probe.samples,
                        DEADLINE_S), "the pipeline did not answer"
            frame = msgpack.unpackb(camera[0])
            objects = msgpack.unpackb(probe.samples["deixis/objects"])
            frame["stamp"].update(trial=2**62, seq=0, run=0)
            objects["stamp"].update(trial=2**62, seq=0, run=0)
            probe.put("camera/left", msgpack.packb(frame))
            probe.put("objects", msgpack.packb(objects))
            forged_run = 123456789
            for k in range(30):
                frame["stamp"].update(trial=0, seq=k, run=forged_run)
                probe.put("camera/left", msgpack.packb(frame))
                threading.Event().wait(0.02)
            n = len(acks)
            assert poll(lambda: len(acks) >= n + 30, DEADLINE_S), f"the fields' acks stopped at {len(acks)}"
            assert not [a for a in acks if a["stamp"].get("trial") == 2**62 or a["stamp"].get("run") == forged_run]
            infos = probe.infos()
            cam = "deixis/camera/left"
            assert infos["perception"]["counters"][cam]["foreign"] >= 31
            assert infos["features"]["counters"][cam]["foreign"] >= 31
            assert infos["fields"]["counters"]["deixis/objects"]["foreign"] == 1
            assert infos["fields"]["source_runs"] == 0
        finally:
            for s in subs:
                s.undeclare()
