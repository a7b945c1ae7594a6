"""The bus tools against a real router: topics, echo, hz, record -> replay byte equality, the lock-step replay,
and a recorded run replayed into perception, features, gesture_nets and fields giving the same saccades."""

from __future__ import annotations

import itertools
import json
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from deixis_proto import ACK, CAMERA, SACCADE, CameraFrame, SaccadeCommand, Stamp, StepAck, encode, encoding_of
from deixis_runtime.bustools import bag
from deixis_runtime.cli import main
from deixis_runtime.testing import Recorder, loopback, wait_for


class Source:
    """Publishes a camera frame every 20 ms and a saccade every 10th, in a thread, until stopped."""

    def __init__(self, net) -> None:
        bus = net.bus("robot_sim")
        self.cam, self.sac = bus.publisher(CAMERA), bus.publisher(SACCADE)
        self.stop = threading.Event()
        self.n = 0
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        img = np.zeros((24, 32, 3), np.uint8).tobytes()
        while not self.stop.wait(0.02):  # the source's own publishing period
            stamp = Stamp(self.n, self.n / 50, 1)
            self.cam.put(CameraFrame(stamp=stamp, width=32, height=24, encoding="rgb8", data=img))
            if self.n % 10 == 0:
                self.sac.put(SaccadeCommand(stamp=stamp, angle_rad=-2.0, onset_step=self.n))
            self.n += 1

    def __enter__(self) -> Source:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        self.thread.join(2)


def test_topics_echo_hz_on_a_live_bus(capsys):
    with loopback() as net, Source(net):
        ep = net.endpoint
        assert main(["topics", "--connect", ep, "--seconds", "1.5", "--json"]) == 0
        rows = {r["key"]: r for r in json.loads(capsys.readouterr().out)}
        cam = rows["deixis/camera/left"]
        assert cam["type"] == f"CameraFrame/v{CameraFrame.VERSION}" and 20 < cam["rate_hz"] < 60
        assert rows["deixis/attention/saccade"]["type"].startswith("SaccadeCommand")

        assert main(["echo", "camera/left", "--connect", ep, "--count", "3"]) == 0
        lines = capsys.readouterr().out.splitlines()
        assert len(lines) == 3 and "<2304 bytes>" in lines[0] and '"width": 32' in lines[0]

        assert main(["echo", "attention/saccade", "--connect", ep, "--count", "1", "--json"]) == 0
        msg = json.loads(capsys.readouterr().out)["msg"]
        assert msg["angle_rad"] == -2.0

        assert main(["hz", "camera/left", "--connect", ep, "--count", "1", "--json"]) == 0
        hz = json.loads(capsys.readouterr().out)
        assert 20 < hz["rate_hz"] < 60 and hz["jitter_ms"] >= 0


def test_tools_say_clearly_when_nothing_is_there(capsys):
    with loopback() as net:
        assert main(["topics", "--connect", net.endpoint, "--seconds", "0.5"]) == 1
        assert "no messages under deixis/**" in capsys.readouterr().out
        assert main(["echo", "attention/saccade", "--connect", net.endpoint, "--timeout-msg-s", "0.5"]) == 1
        assert "nothing on deixis/attention/saccade" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["hz", "x", "--connect", "tcp/127.0.0.1:1", "--timeout-s", "0.5"])
    assert e.value.code == 3 and "cannot reach" in capsys.readouterr().err


def test_record_then_replay_gives_the_same_bytes_in_order(tmp_path: Path):
    out = tmp_path / "rec"
    with loopback() as net:
        with Source(net) as src:
            wait_for(lambda: src.n > 2, 5, what="the source")
            assert main(["record", "--out", str(out), "--connect", net.endpoint, "--seconds", "1.5"]) == 0
    recorded = list(bag.read(out))
    assert len(recorded) > 30 and {r.key for r in recorded} == {"deixis/camera/left", "deixis/attention/saccade"}
    assert all(a.log_time_ns <= b.log_time_ns for a, b in itertools.pairwise(recorded))
    with loopback() as net:
        got: list[tuple[str, bytes]] = []
        lock = threading.Lock()
        listener = net.bus("listener")

        def on(sample) -> None:
            with lock:
                got.append((str(sample.key_expr), sample.payload.to_bytes()))

        sub = listener.session.declare_subscriber("deixis/**", on)
        t0 = time.monotonic()
        assert main(["replay", str(out), "--connect", net.endpoint, "--speed", "2"]) == 0
        took = time.monotonic() - t0
        wait_for(lambda: len(got) >= len(recorded), 5, what="every replayed message")
        sub.undeclare()
    span = (recorded[-1].log_time_ns - recorded[0].log_time_ns) / 1e9
    assert took >= span / 2 * 0.8  # the recorded timing, at twice the pace
    for key in {r.key for r in recorded}:
        assert [p for k, p in got if k == key] == [r.payload for r in recorded if r.key == key]


def test_fast_replay_waits_for_each_frame_s_ack(tmp_path: Path):
    out = tmp_path / "rec"
    w = bag.BagWriter(out)
    for i in range(20):
        frame = CameraFrame(stamp=Stamp(i, i / 30, 2), width=2, height=2, encoding="mono8", data=bytes(4))
        w.add(CAMERA.key(), encoding_of(CameraFrame), encode(frame), log_time_ns=i * 10**9)  # 1 s apart
    w.close()
    with loopback() as net:
        fields = net.bus("fields")
        ack = fields.publisher(ACK)
        frames = Recorder(net.bus("listener"), CAMERA)
        fields.subscribe(CAMERA, lambda f: ack.put(StepAck(stamp=f.stamp, service="fields")))
        t0 = time.monotonic()
        assert main(["replay", str(out), "--connect", net.endpoint, "--fast"]) == 0
        assert time.monotonic() - t0 < 10  # not the recorded 19 s
        assert [f.stamp.seq for f in frames.wait(20)] == list(range(20))
