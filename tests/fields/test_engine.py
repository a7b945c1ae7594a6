"""The simulator's dynamics: peaks form, hold and relax; saccades are detected and reset; batches are loops.

The tests that take `simulate` run on every back end installed here (conftest.py).
"""

import math

import numpy as np
import pytest

from deixis_fields.spec import ModelSpec, ProtocolSpec, Saccade, Stimulus
from deixis_fields.trial import LiveTrial, TrialSetup, run_condition


def one_field(c_exc=10.0, noise=0.0):
    return ModelSpec({
        "name": "one",
        "space": {"samples": 101, "min": -50, "max": 50},
        "elements": {"u": {"kind": "field", "tau": 20.0, "h": -5.0, "beta": 1.0, "noise": noise,
                           "noise_sigma": 2.0}},
        "couplings": [{"source": "u", "target": "u", "kind": "kernel", "c_exc": c_exc, "sigma_exc": 4.0,
                       "c_inh": 5.0, "sigma_inh": 10.0, "c_glob": 0.05}],
        "inputs": {"spot": {"target": "u", "shape": "gauss", "sigma": 4.0, "amplitude": 8.0}},
    })


def test_peak_forms_under_strong_input_holds_and_relaxes_without_it(simulate):
    eng = simulate(one_field(), [0], saccade=Saccade(node="u", motor="u"))
    eng.set_stimuli([Stimulus("spot", position=10.0)])
    eng.step(300)
    u = eng.activations()["u"]
    assert np.argmax(u) == 60 and u[60] > 3.0  # position 10 -> index 60
    assert u[10] < -4.0  # far away stays below rest, pushed by the surround
    eng.step(300)
    assert np.allclose(eng.activations()["u"], u, atol=0.05)  # a stable peak holds
    eng.set_stimuli([])
    eng.step(600)
    assert eng.activations()["u"].max() < -4.0  # no self-sustained peak at this strength: back to rest


def test_iowa_saccade_is_detected_and_the_system_resets(simulate):
    model, protocols = ModelSpec.load("iowa"), ProtocolSpec.load("iowa")
    eng = simulate(model, [3], saccade=protocols.saccade(), first_saccade=False)
    eng.set_stimuli([Stimulus("visual", 110.0, 1.0, 46), Stimulus("gaze_drive", 0, 4.0)])
    events = []
    for _ in range(40):
        events += eng.step(25)
        if any(e.offset for e in events):
            break
    begun = [e for e in events if e.offset is None]
    ended = [e for e in events if e.offset is not None]
    assert begun and ended and ended[0].onset == begun[0].onset < ended[0].offset
    assert ended[0].amplitude > 0  # rightward, towards +110
    assert abs(begun[0].landing - 110) < 30  # this trial's landing; the batch's median is held closer below
    f = eng.outputs()[0]
    assert f[eng.slices["r"]][0] < 0.05  # reset node back off
    assert eng.integ[0] == 0.0 or abs(eng.integ[0]) < 1.0  # integrator restarted at offset
    assert eng.activations()["s"].max() < 0  # the motor peak was erased
    batch = simulate(model, [3] * 16, saccade=protocols.saccade())
    batch.set_stimuli(eng.stimuli)
    batch.step(600)
    assert np.median(batch.landing) == pytest.approx(110, abs=8)  # one trial's landing scatters by SD ~9


def test_a_batch_equals_a_loop_of_single_trials():
    model, protocols = ModelSpec.load("paper"), ProtocolSpec.load("paper")
    batch = run_condition(TrialSetup(model, protocols, 11, batch=4), "congruent", 4)
    for k in range(4):
        single = live_trial_onset(model, protocols, "congruent", seed=11, trial=k)
        assert single == batch.onset[k]


def test_a_simulated_batch_is_a_loop_of_single_trials(simulate):
    model = ModelSpec.load("paper")
    eng = simulate(model, [5, 5, 5], [0, 1, 2])
    eng.set_stimuli([Stimulus("object", -2 * math.pi / 3), Stimulus("gaze_drive", 0, 4.0)])
    eng.step(120)
    for k in range(3):
        one = simulate(model, [5], [k])
        one.set_stimuli(eng.stimuli)
        one.step(120)
        assert np.allclose(one.u[0], eng.u[k], rtol=0, atol=1e-9)


def live_trial_onset(model, protocols, name, seed, trial):
    cond = protocols.condition(name)
    live = LiveTrial(TrialSetup(model, protocols, seed, first_saccade=True), trial=trial)
    live.engine.set_stimuli(cond.active(1))
    for t in range(1, cond.t_max + 1):
        if t in cond.change_steps():
            live.engine.set_stimuli(cond.active(t))
        live.advance(1)
        if live.engine.onset[0] >= 0:
            return int(live.engine.onset[0])
    return -1


def test_determinism_same_seed_same_result_other_seed_other_result():
    model, protocols = ModelSpec.load("iowa"), ProtocolSpec.load("iowa")
    a = run_condition(TrialSetup(model, protocols, 2), "none", 6)
    b = run_condition(TrialSetup(model, protocols, 2), "none", 6)
    c = run_condition(TrialSetup(model, protocols, 3), "none", 6)
    assert np.array_equal(a.onset, b.onset) and np.array_equal(a.amplitude, b.amplitude)
    assert not np.array_equal(a.onset, c.onset)


def test_live_trial_matches_the_batch_protocol():
    model, protocols = ModelSpec.load("paper"), ProtocolSpec.load("paper")
    batch = run_condition(TrialSetup(model, protocols, 4), "object", 2)
    live = LiveTrial(TrialSetup(model, protocols, 4), trial=1)
    live.set_object(-2 * math.pi / 3)
    onset = None
    while onset is None and live.step < 3000:
        for ev in live.advance(33):
            onset = onset or ev.onset
    assert onset == batch.onset[1]
    live.reset(seed=4, trial=1)
    assert live.step == 0 and live.inputs()["object"] is None


def test_live_parameter_change_keeps_state():
    model = ModelSpec.load("paper")
    live = LiveTrial(TrialSetup(model, ProtocolSpec.load("paper"), 1))
    live.set_object(-2.0)
    live.advance(50)
    before = live.activations()["p"].copy()
    live.set_param("a_object", 0.0)
    assert np.array_equal(live.activations()["p"], before)
    live.advance(400)
    assert live.activations()["p"].max() < before.max()
    with pytest.raises(ValueError, match="nope"):
        live.set_param("nope", 1.0)


def test_field_noise_is_smoothed_white_noise_scaled_with_sqrt_dt(simulate):
    """One step from u = 0 with τ → ∞ leaves exactly q·√Δt·(G_σq ∗ ξ): per-unit SD ≈ 0.376·q (σ_q = 2)."""
    spec = ModelSpec({"name": "noise", "space": {"samples": 301, "min": 0, "max": 300},
                      "elements": {"u": {"kind": "field", "tau": 1e15, "h": 0.0, "beta": 1.0, "noise": 2.0,
                                         "noise_sigma": 2.0}}})
    for dt, want in ((1.0, 0.376 * 2.0), (0.25, 0.376 * 2.0 * 0.5)):
        eng = simulate(spec, [1] * 400, saccade=Saccade(node="u", motor="u"), dt=dt)
        eng.u = np.zeros_like(eng.u)
        eng.step(1)
        inner = eng.u[:, 20:-20]
        assert inner.std() == pytest.approx(want, rel=0.03)
        lag1 = np.corrcoef(inner[:, :-1].ravel(), inner[:, 1:].ravel())[0, 1]
        assert 0.8 < lag1 < 0.95  # smoothed: neighbours are correlated
        assert eng.u[:, 0].std() < inner.std() * 0.85  # zero padding: the edge unit sums fewer samples
