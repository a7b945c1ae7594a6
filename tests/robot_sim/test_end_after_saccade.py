"""A trial can end shortly after its first saccade, so an experiment does not render what it will not use."""

from __future__ import annotations

import math

from deixis_proto import ACK, CAMERA, SACCADE, TRUTH, SaccadeCommand, StepAck
from deixis_robot_sim.service import RobotSimService
from deixis_runtime.testing import Recorder, loopback, running, wait_for


def test_trial_ends_after_the_first_saccade_and_the_next_starts_at_seq_0():
    with loopback() as net:
        fields = net.bus("fields")
        acks, saccades = fields.publisher(ACK), fields.publisher(SACCADE)
        truths = Recorder(net.bus("observer"), TRUTH)

        def on_frame(frame):
            if frame.stamp.seq == 3:
                saccades.put(SaccadeCommand(stamp=frame.stamp, angle_rad=-2 * math.pi / 3, onset_step=100))
            acks.put(StepAck(stamp=frame.stamp, service="fields", model_step=round(frame.stamp.sim_time_s * 1000)))

        fields.subscribe(CAMERA, on_frame)
        with running(RobotSimService, net.bus("robot_sim"), clock="lockstep", scenario="object", trials=2,
                     duration_s=1.0, end_after_saccade_s=0.1) as svc:
            wait_for(lambda: svc._thread is None or not svc._thread.is_alive(), 60, what="both trials")
        got = truths.wait(14, 10)
        # a frame resent before the fields' subscription was live repeats its stamp: count each frame once
        seqs = [t.stamp.seq for i, t in enumerate(got) if i == 0 or got[i - 1].stamp.key != t.stamp.key]
        # frames 0..3, the saccade applied after frame 3, 3 more frames (0.1 s at 30 fps), then frame 7 ends it
        assert seqs == [*range(7), *range(7)], seqs
        assert [t.stamp.trial for t in got] == sorted(t.stamp.trial for t in got) and got[-1].stamp.trial == 1
