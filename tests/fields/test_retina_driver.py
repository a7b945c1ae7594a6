"""The retina model's live driver on synthetic frames (no bus): retinotopic inputs, 2-D commands, remapping.

Why these: the driver is where pixels become degrees (from the frame's own centre, not a fixed image size),
where a saccade becomes a 2-D command robot_sim aims at, and where the fields follow the eyes by a shift
instead of the paper driver's release; each is checked on frames made here, so a failure names the driver and
not the pipeline.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from deixis_fields.retina_driver import ImageGeometry, RetinaDriver
from deixis_fields.service.driver import FrameRules
from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_fields.trial import TrialSetup
from deixis_proto import DetectedObject, EyeState, Objects, PointingEstimate, Stamp


def seen(px: tuple[float, float], size: tuple[int, int] = (320, 240)) -> DetectedObject:
    """What perception reports for a blob at `px` in a frame of `size`: its angle and distance around the centre."""
    cx, cy = (size[0] - 1) / 2, (size[1] - 1) / 2
    dx, dy = px[0] - cx, cy - px[1]
    return DetectedObject("ball", math.atan2(dy, dx), px, 50.0, distance_px=math.hypot(dx, dy))


def driver(quiet: bool = False) -> RetinaDriver:
    model = ModelSpec.load("retina")
    for name in ("q_p", "q_r_field", "q_a", "q_s", "q_r", "q_x") if quiet else ():
        model.set_param(name, 0.0)
    return RetinaDriver(TrialSetup(model, ProtocolSpec.load("retina"), 0, first_saccade=False), FrameRules())


def feed(d: RetinaDriver, seq: int, objects: list[DetectedObject], pointing: PointingEstimate | None = None,
         gaze: EyeState | None = None):
    stamp = Stamp(seq=seq, sim_time_s=seq / 30)
    d.offer(Objects(stamp=stamp, objects=objects))
    d.offer(pointing or PointingEstimate(stamp=stamp, gesture=False))
    if gaze is not None:
        d.offer(gaze)
    (p,) = d.ready()
    return d.process(p)


def centroid(field: np.ndarray, d: RetinaDriver) -> tuple[float, float]:
    w = np.clip(field, 0.0, None)
    g = d.engine.grid
    return float((w.sum(axis=0) * g.xs).sum() / w.sum()), float((w.sum(axis=1) * g.ys).sum() / w.sum())


BELOW_PX = (159.5, 119.5 + 80.0)  # straight below the line of sight, 80 px out: (0, -17.3) degrees


@pytest.fixture(scope="module")
def first_saccade():
    """Frames of a ball straight below the gaze until the first saccade: (driver, the output that carried it,
    p's centroid on the frame before)."""
    d = driver()
    before = None
    for seq in range(60):
        out = feed(d, seq, [seen(BELOW_PX)])
        if out.commands:
            return d, out, before
        if d.engine.activations()["p"].max() > 0:
            before = centroid(d.engine.activations()["p"], d)
    raise AssertionError("no saccade in 2 s to a ball straight below the gaze")


def test_an_object_straight_below_the_gaze_gives_a_saccade_to_its_place(first_saccade):
    d, out, _ = first_saccade
    (cmd,) = out.commands
    az, el = cmd.target_deg
    assert math.hypot(az - 0.0, el - (-17.27)) < 4.0, cmd  # the motor field's own place: within 2 samples
    assert abs(cmd.angle_rad - (-math.pi / 2)) < 0.25  # its polar angle around the image centre (no ahead_px)
    assert cmd.onset_step == out.saccades[0].onset and 0 < cmd.onset_step <= out.model_step
    assert d.geometry.from_frame and d.geometry.centre_px == pytest.approx((159.5, 119.5))


def test_at_the_saccade_the_perception_field_is_remapped_by_its_vector(first_saccade):
    d, out, before = first_saccade
    (v,) = out.remaps
    assert v == out.commands[0].target_deg
    after = centroid(d.engine.activations()["p"], d)
    # what was seen at q is at q - v: the ball's peak is now near the fovea, not released
    assert math.hypot(after[0] - (before[0] - v[0]), after[1] - (before[1] - v[1])) < 1.0, (before, v, after)
    assert d.engine.activations()["p"].max() > 0
    assert d.flight.moving and all(s.input == "gaze_drive" for s in d.engine.stimuli)  # suppressed in flight


def test_inputs_come_back_when_the_robot_says_the_eyes_landed():
    d = driver(quiet=True)
    feed(d, 0, [seen(BELOW_PX)], gaze=EyeState(stamp=Stamp(seq=0, sim_time_s=0.0), pan_rad=0.0, tilt_rad=0.0,
                                              gaze_dir=(0.0, 1.0, 0.0)))
    assert [s.input for s in d.stimuli] == ["object"]
    d.flight.start(0.0, -1.0)  # a command to angle -1.0 is in flight
    moving = EyeState(stamp=Stamp(seq=1, sim_time_s=1 / 30), pan_rad=0.0, tilt_rad=0.0, gaze_dir=(0.0, 1.0, 0.0),
                      fixation_angle_rad=-1.0, settled=False)
    assert not feed(d, 1, [seen(BELOW_PX)], gaze=moving).landed and d.stimuli == []
    landed = EyeState(stamp=Stamp(seq=2, sim_time_s=2 / 30), pan_rad=0.1, tilt_rad=0.0, gaze_dir=(0.0, 1.0, 0.0),
                      fixation_angle_rad=-1.0, settled=True, ahead_px=(200.0, 80.0))
    assert feed(d, 2, [seen((159.5, 119.5))], gaze=landed).landed
    assert [s.input for s in d.stimuli] == ["object"] and d.ahead_px == (200.0, 80.0)
    assert (d.stimuli[0].position, d.stimuli[0].y) == pytest.approx((0.0, 0.0))  # now in the fovea


def test_degrees_come_from_the_frame_not_a_fixed_image_size():
    small, large = ImageGeometry(), ImageGeometry()
    small.see([seen((159.5 + 40, 119.5 + 60))])
    large.see([seen((319.5 + 80, 239.5 + 120), size=(640, 480))])
    assert large.centre_px == pytest.approx((319.5, 239.5)) and large.focal_px == pytest.approx(2 * small.focal_px,
                                                                                                rel=1e-2)
    assert large.degrees((319.5 + 80, 239.5 + 120)) == pytest.approx(small.degrees((159.5 + 40, 119.5 + 60)),
                                                                     abs=0.1)
    az, el = small.degrees((159.5 + 40, 119.5 + 60))
    assert small.pixel((az, el)) == pytest.approx((159.5 + 40, 119.5 + 60))  # proto's target_deg inverse


def test_pointing_is_a_ray_from_the_hand_in_the_pointed_direction():
    d = driver(quiet=True)
    stamp = Stamp(seq=0, sim_time_s=0.0)
    point = PointingEstimate(stamp=stamp, gesture=True, edge_angle_rad=-2 * math.pi / 3, edge_strength=0.5)
    feed(d, 0, [seen(BELOW_PX)], pointing=point,
         gaze=EyeState(stamp=stamp, pan_rad=0.0, tilt_rad=0.0, gaze_dir=(0.0, 1.0, 0.0), ahead_px=(199.5, 99.5)))
    (ray,) = [s for s in d.stimuli if s.input == "edge"]
    hand = d.geometry.degrees((199.5, 99.5))
    assert (ray.position, ray.y) == pytest.approx(hand) and ray.amplitude == 1.0  # strength 1 unless told
    assert ray.direction == pytest.approx(-2 * math.pi / 3, abs=0.05)
    assert not [s for s in d.stimuli if s.input == "flow"]  # a network that says nothing gives no ray


def test_a_moving_hand_is_the_motion_input_at_the_hand():
    d = driver(quiet=True)
    stamp = Stamp(seq=0, sim_time_s=0.0)
    moving = PointingEstimate(stamp=stamp, gesture=True, edge_angle_rad=-1.0, flow_angle_rad=-1.1)
    feed(d, 0, [seen(BELOW_PX)], pointing=moving,
         gaze=EyeState(stamp=stamp, pan_rad=0.0, tilt_rad=0.0, gaze_dir=(0.0, 1.0, 0.0), ahead_px=(199.5, 99.5)))
    (motion,) = [s for s in d.stimuli if s.input == "hand_motion"]
    assert (motion.position, motion.y) == pytest.approx(d.geometry.degrees((199.5, 99.5)))  # where the rays start
    assert motion.amplitude == 1.0  # its strength is the model file's (a_motion)
    stamp = Stamp(seq=1, sim_time_s=1 / 30)
    held = PointingEstimate(stamp=stamp, gesture=True, edge_angle_rad=-1.0)
    feed(d, 1, [seen(BELOW_PX)], pointing=held,
         gaze=EyeState(stamp=stamp, pan_rad=0.0, tilt_rad=0.0, gaze_dir=(0.0, 1.0, 0.0), ahead_px=(199.5, 99.5)))
    assert not [s for s in d.stimuli if s.input == "hand_motion"]  # a held hand carries no news
