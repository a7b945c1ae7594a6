"""One TrialSetup is the one way to build a trial: batch runs, sweeps, live trials and the frame driver all
start from it, so a run cannot pass its pieces down inconsistently."""

import dataclasses

import numpy as np
import pytest

from deixis_fields import STEP_MS, Simulator, build
from deixis_fields.service.driver import FrameDriver, FrameRules
from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_fields.trial import LiveTrial, TrialSetup, run_condition
from deixis_lab.fields.sweep import cell_name, sweep, sweep_protocols


@pytest.fixture(scope="module")
def setup():
    return TrialSetup(ModelSpec.load("paper"), ProtocolSpec.load("paper"), seed=3, batch=2)


def test_a_setup_is_frozen_and_its_batch_size_does_not_change_the_saccades(setup):
    a = run_condition(setup, "congruent", 3)
    b = run_condition(dataclasses.replace(setup, batch=3), "congruent", 3)
    assert a.onset.tolist() == b.onset.tolist() and np.allclose(a.landing, b.landing, rtol=0, atol=1e-9)
    with pytest.raises(dataclasses.FrozenInstanceError):
        setup.seed = 4  # type: ignore[misc]


def test_a_sweep_cell_is_the_condition_run_on_the_grid(setup):
    ball = -2.0
    [cell] = sweep(setup, [ball], [None], 2)
    grid = dataclasses.replace(setup, protocols=sweep_protocols(setup.protocols, "congruent", [ball], [None]))
    res = run_condition(grid, cell_name(ball, None), 2)
    assert cell.trials == 2 and cell.saccades == int((res.onset >= 0).sum())


def test_a_live_trial_runs_on_past_its_saccades_unless_told(setup):
    live, explicit = LiveTrial(setup, trial=1), LiveTrial(dataclasses.replace(setup, first_saccade=False), trial=1)
    assert not live.first_saccade and live.background == explicit.background
    assert LiveTrial(dataclasses.replace(setup, first_saccade=True)).first_saccade
    for t in (live, explicit):
        t.set_object(-2.0)
        t.advance(50)
    assert np.array_equal(live.engine.u, explicit.engine.u)


def test_a_driver_from_a_setup_and_rules(setup):
    rules = FrameRules(input_timeout_s=0.2, max_gap_steps=100)
    d = FrameDriver(dataclasses.replace(setup, first_saccade=False), rules)
    assert (d.rules.input_timeout_s, d.rules.max_gap_steps, d.setup.seed) == (0.2, 100, 3)
    assert np.array_equal(d.trial.engine.u, LiveTrial(setup, trial=0).engine.u)


def test_sim_time_maps_to_steps_by_the_engine_time_step():
    model = ModelSpec.load("iowa")
    assert Simulator(build(model), [0]).dt == STEP_MS == 1.0
    assert build(model).steps_in(1.2345) == 1234 and Simulator(build(model, dt=2.0), [0]).steps_in(1.2345) == 617
