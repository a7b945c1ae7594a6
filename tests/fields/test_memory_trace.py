"""Memory traces (traces.py, model.MemoryTrace) and the cueing model's sub-threshold pointing inputs.

Why these tests: the trace is what carries a cue across the SOA in models/cueing.toml, so its three rules
(build where the field's output exceeds the threshold, decay elsewhere while it does somewhere, stay where it
does nowhere) and its feedback are checked against the recurrence written out here; the compiled and numpy
paths must give the same bits with a trace as without; and the cueing model's edge and flow inputs must each
be too weak to ignite the pointing field, their coincidence strong enough.
"""

import math

import numpy as np
import pytest

from deixis_fields import Simulator, build
from deixis_fields.spec import ModelSpec, SpecError, Stimulus

N = 41


def one_field(tau_build: float = 20.0, tau_decay: float = 50.0, c_mem: float = 0.0) -> ModelSpec:
    """A noise-free field u (τ 10, h −5, no interactions), a trace m over it, m fed back with weight c_mem."""
    return ModelSpec({
        "name": "trace-test",
        "space": {"samples": N, "min": 0.0, "max": float(N - 1)},
        "params": {"c_mem": c_mem, "tb": tau_build, "td": tau_decay},
        "elements": {"u": {"kind": "field", "tau": 10.0, "h": -5.0, "beta": 1.0},
                     "r": {"kind": "node", "tau": 10.0, "h": -5.0, "beta": 4.0},
                     "s": {"kind": "field", "tau": 10.0, "h": -5.0, "beta": 4.0}},
        "traces": {"m": {"source": "u", "tau_build": "tb", "tau_decay": "td", "threshold": 0.5}},
        "couplings": [{"kind": "preshape", "source": "m", "target": "u", "weight": "c_mem"}],
        "inputs": {"bump": {"target": "u", "shape": "gauss", "sigma": 2.0, "amplitude": 10.0}},
    })


def outputs(eng: Simulator) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * eng.u[0, eng.slices["u"]]))


def test_a_trace_builds_where_the_output_exceeds_the_threshold_and_decays_elsewhere():
    eng = Simulator(build(one_field()), [0])
    tb, td = 20.0, 50.0
    ref = np.zeros(N)
    eng.set_stimuli([Stimulus("bump", 10.0)])
    for _ in range(150):  # a peak at 10: the trace builds there towards f, and nowhere else
        f = outputs(eng)
        active = f > 0.5
        if active.any():
            ref = np.where(active, ref + (f - ref) / tb, ref * (1 - 1 / td))
        eng.step(1)
    m = eng.memory()["m"]
    assert np.allclose(m, ref, rtol=0, atol=1e-12)
    assert m[10] > 0.9 and m[30] == 0.0 and outputs(eng)[10] > 0.99
    built = m.copy()
    eng.set_stimuli([Stimulus("bump", 30.0)])  # the peak moves: m decays at 10 while it builds at 30
    for _ in range(200):
        f = outputs(eng)
        active = f > 0.5
        if active.any():
            ref = np.where(active, ref + (f - ref) / tb, ref * (1 - 1 / td))
        eng.step(1)
    m = eng.memory()["m"]
    assert np.allclose(m, ref, rtol=0, atol=1e-12)
    assert m[30] > 0.9 and 0 < m[10] < built[10] * (1 - 1 / td) ** 150  # the old peak's place has decayed
    eng.set_stimuli([])  # no peak anywhere: the trace stays as it is (COSIVINA's rule)
    eng.step(100)
    assert not (outputs(eng) > 0.5).any()
    held = eng.memory()["m"]
    eng.step(300)
    assert np.array_equal(eng.memory()["m"], held)


def test_a_trace_fed_back_is_a_preshape_of_its_field():
    """With the peak gone and the trace held, the field relaxes to h + c_mem·m: the trace as an input."""
    eng = Simulator(build(one_field(c_mem=3.0)), [0])
    eng.set_stimuli([Stimulus("bump", 20.0)])
    eng.step(200)
    eng.set_stimuli([])
    eng.step(400)
    m = eng.memory()["m"]
    assert m[20] > 0.8
    u = eng.u[0, eng.slices["u"]]
    assert np.allclose(u, -5.0 + 3.0 * m, rtol=0, atol=1e-9) and u.max() < 0  # held below threshold
    eng.reset()
    assert not eng.memory()["m"].any()  # a new trial starts with no trace


def test_the_compiled_and_numpy_paths_give_the_same_bits_with_a_trace():
    pytest.importorskip("numba")
    model = ModelSpec.load("cueing")
    stimuli = [Stimulus("edge", -5 * math.pi / 6), Stimulus("flow", -5 * math.pi / 6),
               Stimulus("gaze_drive", 0, 4.0)]

    def run(compiled: bool, batch: int):
        eng = Simulator(build(model), [3] * batch, list(range(batch)), first_saccade=False,
                        backend="numba" if compiled else "numpy")
        eng.set_stimuli(stimuli)
        eng.step(120)
        eng.set_stimuli(stimuli[2:])
        eng.step(180)
        return eng

    for batch in (1, 3):
        fast, slow = run(True, batch), run(False, batch)
        assert fast.mem is not None and slow.mem is not None and fast.mem.max() > 0.3  # a trace was built
        assert np.array_equal(fast.u, slow.u) and np.array_equal(fast.mem, slow.mem)


def test_a_model_file_states_its_traces_and_the_torch_engine_refuses_them():
    data = one_field().data
    bad = {**data, "traces": {"m": {**data["traces"]["m"], "source": "r"}}}
    with pytest.raises(SpecError, match=r"traces.m: source 'r' is not a field"):
        ModelSpec(bad)
    wrong = {**data, "couplings": [{"kind": "preshape", "source": "u", "target": "u", "weight": 1.0}]}
    with pytest.raises(SpecError, match=r"a preshape coupling cannot go from a field to a field"):
        ModelSpec(wrong)
    pytest.importorskip("torch")
    with pytest.raises(SpecError, match=r"the torch back end cannot integrate memory traces \(traces.m\)"):
        Simulator(build(ModelSpec.load("cueing")), [0], backend="torch")


def ptr_peak(stimuli: list[Stimulus], steps: int = 300) -> float:
    """The cueing model's pointing field, noise off: its highest activation over `steps` of these inputs."""
    model = ModelSpec.load("cueing", variant="7")
    for q in ("q_p", "q_r_field", "q_a", "q_s", "q_r", "q_x"):
        model.set_param(q, 0.0)
    eng = Simulator(build(model), [0])
    eng.set_stimuli([*stimuli, Stimulus("gaze_drive", 0, 4.0)])
    top = -math.inf
    for _ in range(steps):
        eng.step(1)
        top = max(top, float(eng.u[0, eng.slices["ptr"]].max()))
    return top


def test_edge_or_flow_alone_is_below_the_pointing_fields_threshold_and_together_above():
    place = -5 * math.pi / 6
    assert ptr_peak([Stimulus("edge", place)]) < -0.5
    assert ptr_peak([Stimulus("flow", place)]) < -0.5
    assert ptr_peak([Stimulus("edge", place), Stimulus("flow", -math.pi / 6)]) < -0.5  # against its finger
    assert ptr_peak([Stimulus("edge", place), Stimulus("flow", place)]) > 1.0
