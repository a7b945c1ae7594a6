"""Hypothesis strategies of every wire message (valid ones): shared by the codec and the schema tests."""

from __future__ import annotations

import math

from hypothesis import strategies as st

import deixis_proto as p

stamps = st.builds(p.Stamp, st.integers(0, 2**40), st.floats(0, 1e6, allow_nan=False))
floats = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
unit = st.floats(0, 1, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)


@st.composite
def frames(draw):
    w, h = draw(st.integers(1, 16)), draw(st.integers(1, 16))
    enc = draw(st.sampled_from(sorted(p.messages.ENCODINGS)))
    data = draw(st.binary(min_size=w * h * p.messages.ENCODINGS[enc], max_size=w * h * p.messages.ENCODINGS[enc]))
    return p.CameraFrame(stamp=draw(stamps), width=w, height=h, encoding=enc, data=data)


@st.composite
def activations(draw):
    n = draw(st.integers(2, 20))
    names = draw(st.lists(st.sampled_from(["a", "s", "vis", "point"]), unique=True, max_size=4))
    return p.FieldActivation(
        stamp=draw(stamps), step=draw(st.integers(0, 10**6)), x_min_rad=-math.pi, x_max_rad=0.0, samples=n,
        fields={k: draw(st.lists(floats, min_size=n, max_size=n)) for k in names},
        nodes={k: draw(floats) for k in draw(st.lists(st.sampled_from(["r", "x", "g"]), unique=True))},
    )


MESSAGES = {
    p.CameraFrame: frames(),
    p.EyeState: st.builds(p.EyeState, stamp=stamps, pan_rad=floats, tilt_rad=floats,
                          gaze_dir=st.tuples(floats, floats, floats), fixation_angle_rad=st.none() | angle),
    p.SceneTruth: st.builds(p.SceneTruth, stamp=stamps, scenario=st.text(max_size=10), ball_angle_rad=angle,
                            ball_px=st.tuples(floats, floats), pointed_angle_rad=st.none() | angle,
                            phase=st.sampled_from(p.GESTURE_PHASES)),
    p.Objects: st.builds(p.Objects, stamp=stamps, objects=st.lists(st.builds(
        p.DetectedObject, name=st.text(max_size=8), angle_rad=angle, px=st.tuples(floats, floats),
        area_px=st.floats(0, 1e5), above_midline=st.booleans()), max_size=3)),
    p.EdgeFeatures: st.builds(p.EdgeFeatures, stamp=stamps, values=st.lists(unit, min_size=196, max_size=196)),
    p.FlowFeatures: st.one_of(
        st.builds(p.FlowFeatures, stamp=stamps, valid=st.just(True),
                  values=st.lists(unit, min_size=392, max_size=392)),
        st.builds(p.FlowFeatures, stamp=stamps, valid=st.just(False))),
    p.PointingEstimate: st.builds(p.PointingEstimate, stamp=stamps, gesture=st.booleans(),
                                  edge_angle_rad=st.none() | angle, edge_strength=unit,
                                  flow_angle_rad=st.none() | angle, flow_strength=unit),
    p.FieldActivation: activations(),
    p.SaccadeCommand: st.builds(p.SaccadeCommand, stamp=stamps, angle_rad=angle, onset_step=st.integers(0, 10**6)),
    p.StepAck: st.builds(p.StepAck, stamp=stamps, service=st.text(max_size=8), model_step=st.integers(0, 10**6)),
}
