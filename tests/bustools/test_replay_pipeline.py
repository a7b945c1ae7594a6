"""A recorded lock-step run of the whole pipeline, replayed (`deixis replay --fast`) into fresh perception,
features, gesture_nets and fields services: the same saccades, to the step and the angle. What the robot saw
is all the stages need; the bus and the replay add nothing."""

from __future__ import annotations

import threading
from pathlib import Path

from deixis_experiment.launcher import ThreadLauncher
from deixis_experiment.runner import STAGES, ExperimentConfig, Run, fields_settings, wait_live
from deixis_proto import SACCADE, SaccadeCommand, decode
from deixis_runtime.bustools import bag
from deixis_runtime.cli import main
from deixis_runtime.testing import Recorder, loopback, wait_for

ROBOT_KEYS = "camera/left,eyes/state,scene/truth"


def _saccades(items: list[SaccadeCommand]) -> list[tuple[int, int, int, float]]:
    return [(s.stamp.trial, s.stamp.seq, s.onset_step, round(s.angle_rad, 9)) for s in items]


def test_a_recorded_run_replayed_into_the_stages_gives_the_same_saccades(tmp_path: Path):
    rec = tmp_path / "rec"
    cfg = ExperimentConfig(scenarios=("congruent",), trials=1, seed=5, duration_s=1.0, out=None, viewer="off")
    with loopback() as net:
        writer, lock = bag.BagWriter(rec), threading.Lock()

        def on_sample(sample) -> None:
            with lock:
                writer.add(str(sample.key_expr), str(sample.encoding), sample.payload.to_bytes())

        sub = net.bus("recorder").session.declare_subscriber("deixis/**", on_sample)
        launcher = ThreadLauncher(net)
        try:
            run = Run(cfg, launcher, net.bus("experiment"))
            run.start_stages()
            run.scenario("congruent")
        finally:
            launcher.stop_all()
            sub.undeclare()
            with lock:
                writer.close()
    original = _saccades([decode(m.payload, SaccadeCommand, m.key) for m in bag.read(rec, ["attention/saccade"])])
    assert original, "the recorded run made no saccade"

    with loopback() as net:
        launcher = ThreadLauncher(net)
        try:
            for name in STAGES:
                launcher.start(name, {})
            launcher.start("fields", fields_settings(cfg, None))
            bus = net.bus("experiment")
            wait_live(bus, [*STAGES, "fields"], 90, launcher)
            saccades = Recorder(bus, SACCADE)
            assert main(["replay", str(rec), "--connect", net.endpoint, "--fast", "--keys", ROBOT_KEYS]) == 0
            wait_for(lambda: len(saccades.messages) >= len(original), 10, what="the replayed run's saccades")
        finally:
            launcher.stop_all()
    assert _saccades(saccades.messages) == original
