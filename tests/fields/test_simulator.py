"""The simulator's back ends are chosen by name, and a rebuilt model is swapped in with the state kept."""

import math

import numpy as np
import pytest

from deixis_fields import Simulator, Stimulus, build
from deixis_fields.simulator import BACKENDS, available, default_backend
from deixis_fields.spec import ModelSpec, SpecError


def test_the_back_ends_are_named_and_the_default_is_numba_where_it_runs():
    assert set(BACKENDS) == {"numpy", "numba", "torch"}
    why = available()
    assert default_backend() == ("numba" if why["numba"] is None else "numpy")
    sim = Simulator(build(ModelSpec.load("iowa")), [0])
    assert sim.backend.name == default_backend()
    with pytest.raises(ValueError, match=r"unknown back end 'jax' \(known: numpy, numba, torch\)"):
        Simulator(build(ModelSpec.load("iowa")), [0], backend="jax")
    with pytest.raises(ValueError, match="runs on the host, not on device 'cuda'"):
        Simulator(build(ModelSpec.load("iowa")), [0], backend="numpy", device="cuda")


def test_a_rebuilt_model_is_swapped_in_with_the_state_kept(simulate):
    spec = ModelSpec.load("paper")
    sim = simulate(spec, [1])
    sim.set_stimuli([Stimulus("object", -2 * math.pi / 3)])
    sim.step(50)
    before, old = sim.u.copy(), sim.model
    sim.set_param("a_object", 0.0)
    assert sim.model is not old and np.array_equal(sim.u, before)  # a new frozen model, the same state
    assert sim.stimuli and sim.t == 50
    with pytest.raises(SpecError):
        sim.set_param("tau", 0.0)  # refused: the model and its numbers stay as they were
    assert spec.params()["a_object"] == 0.0 and np.array_equal(sim.u, before)
    other = build(ModelSpec.load("iowa"))
    with pytest.raises(SpecError, match="cannot change the model's layout"):
        sim.swap(other)
