"""The retina model (2-D retinotopic fields): where peaks form, the foveal disk, remapping, batch = alone.

Why these: the 2-D model's claims are geometric (a peak where the input is; the fovea a disk of eccentricity,
so an object straight below the gaze is a target and one in the fovea drives x; a saccade shifts what was
seen by minus its vector), and its engine must keep the 1-D engine's promise that trial k of a batch is trial k
run alone. The calibration on the paper's scenarios is a slow test (few trials; the 300-trial table is
docs/results/retina-calibration.md, scripts/retina_results.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from deixis_fields.retina import Grid, polar_to_degrees
from deixis_fields.retina_engine import RetinaEngine
from deixis_fields.retina_patterns import shifted
from deixis_fields.spec import ModelSpec, ProtocolSpec, SpecError, Stimulus
from deixis_fields.trial import TrialSetup, make_engine, run_condition

BALL = polar_to_degrees(-2 * math.pi / 3, 80.0)  # the paper's ball: (-8.8, -15.1) degrees
BELOW = polar_to_degrees(-math.pi / 2, 80.0)  # straight below the gaze, as far out: (0, -17.3)
QUIET = ("q_p", "q_r_field", "q_a", "q_s", "q_r", "q_x")


def _model(quiet: bool = False) -> ModelSpec:
    model = ModelSpec.load("retina")
    for name in QUIET if quiet else ():
        model.set_param(name, 0.0)
    return model


def _run(model: ModelSpec, stimuli: list[Stimulus], steps: int, trials: int = 1,
         first: bool = True) -> RetinaEngine:
    eng = RetinaEngine(model, [0] * trials, list(range(trials)), ProtocolSpec.load("retina").saccade(), first)
    eng.set_stimuli([Stimulus("gaze_drive", 0.0, 4.0), *stimuli])
    eng.step(steps)
    return eng


def _peak(field: np.ndarray, grid: Grid) -> tuple[float, float]:
    """The centroid of the field's activation above 0 (degrees)."""
    w = np.clip(field, 0.0, None)
    return float((w.sum(axis=0) * grid.xs).sum() / w.sum()), float((w.sum(axis=1) * grid.ys).sum() / w.sum())


@pytest.mark.parametrize("place", [BALL, BELOW, (20.0, 10.0)])
def test_a_single_input_gives_a_peak_at_its_2d_place(place):
    eng = _run(_model(quiet=True), [Stimulus("object", place[0], 1.0, y=place[1])], 200, first=False)
    p = eng.activations()["p"]
    x, y = _peak(p, eng.grid)
    assert p.max() > 5 and math.hypot(x - place[0], y - place[1]) < 1.0, (x, y, place)


def test_an_object_straight_below_the_gaze_outside_the_fovea_is_a_saccade_target():
    eng = _run(_model(), [Stimulus("object", BELOW[0], 1.0, y=BELOW[1])], 1500)
    assert eng.onset[0] > 0, "no saccade to the object straight below the gaze"
    assert math.hypot(eng.landing[0] - BELOW[0], eng.landing_y[0] - BELOW[1]) < 4.0


def test_a_foveated_object_drives_the_fixation_node_and_is_no_target():
    eng = _run(_model(), [Stimulus("object", 0.0, 1.0, y=-2.0)], 1000)
    x_out = 1.0 / (1.0 + math.exp(-eng.V[0, eng.nodes.index("x")]))
    assert eng.onset[0] < 0, "a saccade to an object in the fovea"
    assert x_out > 0.9, f"the fixation node's output is {x_out:.2f}: the foveated object does not drive it"


def test_two_seen_objects_each_keep_a_peak_through_a_blind_time():
    """Perception does not select: both objects hold a peak while seen, and both still hold one after 1 s with
    the inputs off (longer than any saccade's blind time until the eyes land), so the one then in the fovea is
    there. With a global term alone (no surround) one of the two died by then."""
    second = polar_to_degrees(-math.pi / 4, 80.0)
    eng = _run(_model(quiet=True), [Stimulus("object", BALL[0], 1.0, y=BALL[1]),
                                    Stimulus("object", second[0], 1.0, y=second[1])], 200, first=False)
    eng.set_stimuli([Stimulus("gaze_drive", 0.0, 4.0)])
    eng.step(1000)
    p, g = eng.activations()["p"], eng.grid
    for x, y in (BALL, second):
        cx, cy = g.index(x, y)
        assert p[round(cy), round(cx)] > 1, (x, y, p[round(cy), round(cx)])


def test_the_foveal_patterns_are_disks_of_eccentricity():
    grid = Grid.of(_model().model().space)
    mask = grid.foveal_mask(1.75)
    centre = ((grid.ny - 1) // 2, (grid.nx - 1) // 2)
    assert mask[centre] == 0.0 and mask.max() > 0.999
    # the same eccentricity in four directions (8 samples right, left, up, down): the same mask value
    cy, cx = centre
    ring = [mask[cy, cx + 8], mask[cy, cx - 8], mask[cy + 8, cx], mask[cy - 8, cx]]
    assert max(ring) - min(ring) == 0.0


def test_a_peak_remapped_by_a_saccade_vector_lands_where_the_object_now_is():
    eng = _run(_model(quiet=True), [Stimulus("object", BALL[0], 1.0, y=BALL[1])], 200, first=False)
    before = _peak(eng.activations()["p"], eng.grid)
    eng.remap(["p"], BALL[0], BALL[1])  # the eyes went to the ball: it is now at the fovea
    after = _peak(eng.activations()["p"], eng.grid)
    assert math.hypot(after[0] - (before[0] - BALL[0]), after[1] - (before[1] - BALL[1])) < 0.3, (before, after)
    assert eng.activations()["p"].min() >= eng.hF[0] - 5  # what came into view is at rest (with the old dip)


def test_shifted_moves_whole_and_fractional_samples_and_fills_at_rest():
    a = np.zeros((5, 7))
    a[2, 3] = 1.0
    out = shifted(a, 2.0, -1.0, -5.0)  # out(q) = a(q + (2, -1)): the 1 moves to column 1, row 3
    assert out[3, 1] == 1.0 and out[:, -2:].tolist() == [[-5.0, -5.0]] * 5 and out[0].tolist() == [-5.0] * 7
    half = shifted(a, 0.5, 0.0, 0.0)
    assert half[2, 2] == 0.5 and half[2, 3] == 0.5


def test_a_ray_runs_from_the_hand_in_the_pointed_direction():
    grid = Grid.of(_model().model().space)
    ray = grid.ray(0.0, 0.0, -2 * math.pi / 3, 1.0, 1.0)
    cx, cy = grid.index(*BALL)
    assert ray[round(cy), round(cx)] > 0.8  # it crosses the ball's place
    ox, oy = grid.index(-BALL[0], -BALL[1])
    assert ray[round(oy), round(ox)] < 1e-6  # and not the opposite side of the hand


def test_a_trial_of_a_batch_is_that_trial_run_alone():
    model, stim = _model(), [Stimulus("object", BELOW[0], 1.0, y=BELOW[1])]
    batch = _run(model, stim, 500, trials=2, first=False)
    alone = RetinaEngine(model, [0], [1], ProtocolSpec.load("retina").saccade(), False)
    alone.set_stimuli([Stimulus("gaze_drive", 0.0, 4.0), *stim])
    for n in (7, 200, 293):  # other chunks than the batch's
        alone.step(n)
    assert np.array_equal(batch.U[1], alone.U[0]) and np.array_equal(batch.V[1], alone.V[0])
    assert [(e.onset, e.offset) for e in batch.events if e.trial == 1] == [(e.onset, e.offset) for e in alone.events]


def test_the_model_file_is_checked_and_the_1d_engine_is_not_used_for_it():
    data = ModelSpec.load("retina").data
    data["space"]["samples_yy"] = 3
    with pytest.raises(SpecError, match="unknown key 'samples_yy'") as err:
        ModelSpec(data)
    assert "\n" not in str(err.value)
    assert isinstance(make_engine(_model(), [0]), RetinaEngine)


@pytest.mark.slow
def test_calibrated_on_the_paper_scenarios():
    """Few trials: the order of the medians and the paper's runs inside the 10th-90th percentiles."""
    setup = TrialSetup(_model(), ProtocolSpec.load("retina"), seed=0, batch=40)
    medians = {}
    for name, paper in (("object", 551), ("congruent", 284), ("incongruent", 807)):
        onset = run_condition(setup, name, 40).onset
        onset = np.where(onset < 0, 3000, onset)
        lo, mid, hi = np.percentile(onset, [10, 50, 90])
        assert lo <= paper <= hi, (name, lo, mid, hi)
        medians[name] = mid
    assert medians["congruent"] < medians["object"] < medians["incongruent"]
