"""The retina model's hand-motion field m: a new movement away from the fovea disengages fixation, once.

Why these: m is what lets the live robot follow a partner's second gesture (its output outside the fovea drives
g and inhibits x) without making the paper's incongruent scene quicker (a hand moving where the eyes look drives
neither), and its habituation node hab makes it a transient, IOWA's tone as an event, not a level held while
anything moves. Each test is a few hundred model steps of one quiet trial.
"""

from __future__ import annotations

import math

import numpy as np

from deixis_fields.retina_engine import RetinaEngine
from deixis_fields.spec import ModelSpec, ProtocolSpec, Stimulus

QUIET = ("q_p", "q_r_field", "q_a", "q_s", "q_r", "q_x", "q_m", "q_hab")
HAND_OUT = (8.8, 15.1)  # the hand seen from the paper's ball: the head's straight-ahead point, 17 degrees out
FOVEATED = Stimulus("object", 0.0, 1.0, y=-2.0)


def _engine() -> RetinaEngine:
    model = ModelSpec.load("retina")
    for name in QUIET:
        model.set_param(name, 0.0)
    eng = RetinaEngine(model, [0], [0], ProtocolSpec.load("retina").saccade(), first_saccade=False)
    eng.set_stimuli([Stimulus("gaze_drive", 0.0, 4.0), FOVEATED])
    eng.step(600)  # the foveated object has made x the fixation
    return eng


def _moving(eng: RetinaEngine, hand: tuple[float, float]) -> None:
    eng.set_stimuli([Stimulus("gaze_drive", 0.0, 4.0), FOVEATED, Stimulus("hand_motion", hand[0], 1.0, y=hand[1])])


def _node(eng: RetinaEngine, name: str) -> float:
    i = eng.nodes.index(name)
    return float(1.0 / (1.0 + math.exp(-eng.betaN[i] * eng.V[0, i])))


def _peripheral_output(eng: RetinaEngine) -> float:
    """Σ (1 − exp(−e²/2σ²))·f(m): what m sends to g and x (times c_mg, c_mx)."""
    i = eng.fields.index("m")
    f = 1.0 / (1.0 + np.exp(-eng.betaF[i] * eng.U[0, i]))
    return float((f * eng.grid.foveal_mask(float(eng.spec.params()["sigma_periphery"]))).sum())


def test_a_new_movement_outside_the_fovea_disengages_fixation_and_one_in_the_fovea_does_not():
    out, fovea = _engine(), _engine()
    assert _node(out, "x") > 0.9 and _node(fovea, "x") > 0.9
    _moving(out, HAND_OUT)
    _moving(fovea, (0.0, 0.0))
    lowest_x, highest_g = 1.0, 0.0
    for _ in range(10):
        out.step(15)
        fovea.step(15)
        lowest_x, highest_g = min(lowest_x, _node(out, "x")), max(highest_g, _node(out, "g"))
        assert _node(fovea, "x") > 0.9  # the hand the eyes look at moves: nothing new
    assert lowest_x < 0.2 and highest_g > 0.9, (lowest_x, highest_g)


def test_the_transient_builds_and_decays_so_a_held_motion_does_not_keep_disengaging():
    eng = _engine()
    _moving(eng, HAND_OUT)
    trace = []
    for _ in range(60):  # the motion held on for 1.2 s
        eng.step(20)
        trace.append(_peripheral_output(eng))
    onset = max(trace[:10])
    assert onset > 1.0 and trace.index(onset) < 10  # it builds within 0.2 s
    assert trace[-1] < 0.25 * onset, (onset, trace[-1])  # and fades while the motion is held
    assert _node(eng, "hab") > 0.2 and _node(eng, "x") > 0.9  # habituated: fixation back on the object


def test_a_movement_seconds_after_the_last_is_an_onset_again():
    eng = _engine()
    _moving(eng, HAND_OUT)
    eng.step(150)  # a gesture's movement, as long as the flow network reports one
    first = _peripheral_output(eng)
    eng.set_stimuli([Stimulus("gaze_drive", 0.0, 4.0), FOVEATED])
    eng.step(2000)  # the hand held still for 2 s
    _moving(eng, HAND_OUT)
    eng.step(150)
    assert _peripheral_output(eng) > 0.5 * first  # hab recovers with its τ (2 s): two thirds of the first
