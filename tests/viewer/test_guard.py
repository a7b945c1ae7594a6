"""No message can crash the viewer: times Rerun cannot take and absurd angles are dropped and counted, absurd
activations clamped and counted, and whatever else raises while drawing is counted, not fatal."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from deixis_proto import (
    CameraFrame,
    DetectedObject,
    EdgeFeatures,
    EyeState,
    FieldActivation,
    FlowFeatures,
    Objects,
    PointingEstimate,
    SaccadeCommand,
    SceneTruth,
    Stamp,
)
from deixis_runtime.testing import loopback
from deixis_viewer.guard import ACTIVATION_LIMIT, INT64_MAX
from deixis_viewer.scene import angle_column
from deixis_viewer.service import ViewerService

pytestmark = pytest.mark.contract  # the services on a loopback router, through this module's helpers

HUGE = 2**64 - 1  # the largest count msgpack carries, and the decoder accepts


@pytest.fixture
def viewer():
    """A viewer with a real Rerun recording (no sink: nothing served), its handlers called directly."""
    with loopback() as net:
        v = ViewerService(ViewerService.config_cls(bus=net.bus_config, serve=False), net.bus("viewer"))
        v.setup()
        yield v


def every_message(stamp: Stamp) -> list:
    return [
        CameraFrame(stamp=stamp, width=4, height=3, encoding="rgb8", data=bytes(36), ahead_px=(1.0, 1.0)),
        EdgeFeatures(stamp=stamp, values=[0.5] * 196),
        FlowFeatures(stamp=stamp, valid=True, values=[0.1] * 392),
        Objects(stamp=stamp, objects=[DetectedObject("ball", -2.0, (100.0, 200.0), 300.0)]),
        PointingEstimate(stamp=stamp, gesture=True, edge_angle_rad=-2.0, edge_strength=1.0),
        activation(stamp),
        SaccadeCommand(stamp=stamp, angle_rad=-2.0, onset_step=5),
        EyeState(stamp=stamp, pan_rad=0.1, tilt_rad=-0.1, gaze_dir=(0.0, 0.0, 1.0)),
        SceneTruth(stamp=stamp, scenario="s", ball_angle_rad=-2.0, ball_px=(1.0, 2.0), pointed_angle_rad=None,
                   phase="none"),
    ]


def activation(stamp: Stamp, values=None, step: int = 33) -> FieldActivation:
    x = np.zeros(11) if values is None else values
    return FieldActivation(stamp=stamp, step=step, x_min_rad=-math.pi, x_max_rad=0.0, samples=11,
                           fields={"s": x, "a": np.zeros(11)}, nodes={"r": 0.0})


@pytest.mark.parametrize("field", ["seq", "trial"])
def test_a_stamp_beyond_int64_on_any_key_is_dropped_and_counted(viewer, field):
    for msg in every_message(Stamp(seq=1, sim_time_s=0.0)):  # the same messages, in range: drawn
        viewer._dispatch(msg)
    assert viewer.errors == 0 and viewer.info()["dropped_out_of_range"] == {}
    stamp = Stamp(seq=HUGE, sim_time_s=0.0) if field == "seq" else Stamp(seq=1, sim_time_s=0.0, trial=HUGE)
    msgs = every_message(stamp)
    for msg in msgs:
        viewer._dispatch(msg)
    info = viewer.info()
    assert info["dropped_out_of_range"] == {f"stamp.{field}": len(msgs)} and info["errors"] == 0
    edge = Stamp(seq=INT64_MAX, sim_time_s=0.0)  # the largest Rerun takes is still drawn
    viewer._dispatch(SaccadeCommand(stamp=edge, angle_rad=-2.0, onset_step=INT64_MAX))
    assert viewer.info()["dropped_out_of_range"] == {f"stamp.{field}": len(msgs)} and viewer.errors == 0


def test_a_saccade_at_1e308_rad_is_dropped_and_counted(viewer):
    viewer._dispatch(activation(Stamp(seq=1, sim_time_s=0.0)))  # the fields' geometry known: columns are drawn
    viewer._dispatch(SaccadeCommand(stamp=Stamp(seq=2, sim_time_s=0.0), angle_rad=1e308, onset_step=5))
    viewer._dispatch(SaccadeCommand(stamp=Stamp(seq=2, sim_time_s=0.0), angle_rad=-2.0, onset_step=HUGE))
    viewer._dispatch(EyeState(stamp=Stamp(seq=3, sim_time_s=0.0), pan_rad=-1e308, tilt_rad=0.0,
                              gaze_dir=(0.0, 0.0, 1.0)))
    assert viewer.info()["dropped_out_of_range"] == {"angle_rad": 1, "onset_step": 1, "gaze_angle": 1}
    assert viewer.errors == 0
    assert angle_column(1e308, -math.pi, 0.0, 301) is None  # overflowed to inf, then round() raised


def test_activations_beyond_the_limit_are_clamped_and_counted(viewer):
    viewer._dispatch(activation(Stamp(seq=1, sim_time_s=0.0), values=np.full(11, 1e308)))
    assert viewer.info()["clamped_activations"] == 1 and viewer.errors == 0
    assert viewer.histories["s"].rows[-1].values.max() <= ACTIVATION_LIMIT


def test_a_drawing_that_raises_is_counted_and_the_viewer_goes_on(viewer, caplog):
    def broken(_msg):
        raise RuntimeError("a bug in a handler")

    viewer.handlers[EyeState] = broken
    for i in range(50):
        viewer._dispatch(EyeState(stamp=Stamp(seq=i, sim_time_s=0.0), pan_rad=0.0, tilt_rad=0.0,
                                  gaze_dir=(0.0, 0.0, 1.0)))
    assert viewer.errors == 50
    assert len([r for r in caplog.records if "drawing it failed" in r.getMessage()]) <= 2  # rate-limited


big_ints = st.sampled_from([0, 1, INT64_MAX, INT64_MAX + 1, HUGE])
big_floats = st.sampled_from([0.0, -1.0, 1e-308, 1e5, -1e5, 1e308, -1e308, math.pi])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seq=big_ints, trial=big_ints, step=big_ints, a=big_floats, b=big_floats, v=big_floats)
def test_no_value_the_decoder_accepts_crashes_the_viewer(viewer, seq, trial, step, a, b, v):
    stamp = Stamp(seq=seq, sim_time_s=0.0, trial=trial)
    msgs = [
        FieldActivation(stamp=stamp, step=step, x_min_rad=a, x_max_rad=b, samples=3, fields={"s": [v, -v, 0.0]},
                        nodes={"r": v}),
        SaccadeCommand(stamp=stamp, angle_rad=a, onset_step=step),
        EyeState(stamp=stamp, pan_rad=a, tilt_rad=b, gaze_dir=(v, v, v), fixation_angle_rad=a),
        SceneTruth(stamp=stamp, scenario="s", ball_angle_rad=a, ball_px=(v, v), pointed_angle_rad=b, phase="hold",
                   fingertip_px=(v, -v), gaze_to_ball_deg=v),
        Objects(stamp=stamp, objects=[DetectedObject("ball", -2.0, (v, -v), abs(v), distance_px=abs(v))]),
        PointingEstimate(stamp=stamp, gesture=True, edge_angle_rad=-2.0, edge_strength=v, flow_angle_rad=-1.0,
                         flow_strength=v),
        CameraFrame(stamp=stamp, width=4, height=3, encoding="rgb8", data=bytes(36), ahead_px=(1e5, -1e5)),
    ]
    for msg in msgs:
        viewer._dispatch(msg)
    assert viewer.errors == 0, viewer.info()
