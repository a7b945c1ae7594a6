"""The engine's fast paths compute the same model: chunked batches, noise blocks, large-batch products.

Why these tests: the engine integrates a batch in chunks of rows, draws noise in blocks whose length depends
on the batch size (drawn ahead on a thread), and forms spectra differently for small and large chunks; each
of these must leave trial k of a batch equal to trial k run alone and keep every noise term in place.
"""

import math

import numpy as np
import pytest

from deixis_fields import Simulator, build, kernels
from deixis_fields.simulator.backends import numba_backend, numpy_backend
from deixis_fields.spec import ModelSpec, Saccade, Stimulus

STIMULI = [Stimulus("object", -2 * math.pi / 3), Stimulus("edge", -0.5), Stimulus("gaze_drive", 0, 4.0)]


def test_a_large_chunked_batch_equals_single_trials_across_noise_blocks(monkeypatch):
    monkeypatch.setattr(numpy_backend, "ROWS", 7)  # 20 trials: chunks of 7, 7, 6 (large-chunk products)
    model = ModelSpec.load("paper")
    eng = Simulator(build(model), [5] * 20, list(range(20)))
    eng.set_stimuli(STIMULI)
    assert eng.noise.C < 256  # the batch's noise blocks are shorter than a single trial's: boundaries differ
    eng.step(300)
    for k in (0, 6, 7, 19):
        one = Simulator(build(model), [5], [k])
        assert one.noise.C == 256
        one.set_stimuli(STIMULI)
        for _ in range(3):
            one.step(100)
        assert np.array_equal(one.u[0], eng.u[k])


@pytest.mark.parametrize("batch", [1, 12, 20])
def test_a_paper_step_is_the_direct_convolution_for_small_and_large_chunks(batch, simulate):
    model = ModelSpec.load("paper")
    for name in ("q_a", "q_s", "q_r", "q_x", "q_p", "q_r_field"):
        model.set_param(name, 0.0)
    eng = simulate(model, list(range(batch)))
    eng.set_stimuli(STIMULI)
    u = np.random.default_rng(0).normal(-2, 3, eng.u.shape)
    u[:, eng.slices["r"]] = -10.0  # no saccade starts: every input is on
    eng.u = u
    u0, f, m = eng.u.copy(), eng.outputs(), eng.model
    want = eng.ext_fixed + eng.ext_supp + f[:, m.node_idx] @ m.node_w  # no saccade runs: inputs on
    want = want + np.stack([f[:, eng.slices[k]].sum(axis=1) for k in eng.fields], axis=1) @ m.sum_w
    for src, tgt, k, mask in m.convs:
        x = f[:, eng.slices[src]] * (1 if mask is None else mask)
        want[:, eng.slices[tgt]] += x @ kernels.conv_matrix(k, eng.n)
    eng.step(1)
    assert np.allclose(eng.u, u0 + m.rate * (want - u0), rtol=0, atol=1e-12)


def test_a_reseeded_engine_is_a_new_engine_of_those_seeds(simulate):
    """A live trial restarts its simulator in place (no rebuilding); it must run as a fresh one would."""
    model = ModelSpec.load("paper")
    eng = simulate(model, [1], [4])
    eng.set_stimuli(STIMULI)
    eng.step(300)
    buffers = [a for pair in eng.noise._pairs for a in pair]
    eng.reseed([2], [5])
    after = [a for pair in eng.noise._pairs for a in pair]
    assert all(a is b for a, b in zip(after, buffers, strict=True))  # the same blocks, already faulted in
    fresh = simulate(model, [2], [5])
    for e in (eng, fresh):
        assert e.t == 0 and not e.events
        e.set_stimuli(STIMULI)
        e.step(500)
    assert np.array_equal(eng.u, fresh.u) and eng.events == fresh.events
    with pytest.raises(ValueError, match=r"per row \(1\), got 2 and 1"):
        eng.reseed([1, 2], [0])


def field_and_node(q_node=0.3):
    return ModelSpec({
        "name": "fn", "space": {"samples": 51, "min": 0, "max": 50},
        "params": {"q_u": 1.0, "q_n": q_node},
        "elements": {"u": {"kind": "field", "tau": 1e15, "h": 0.0, "beta": 1.0, "noise": "q_u", "noise_sigma": 2.0},
                     "n": {"kind": "node", "tau": 1e15, "h": 0.0, "beta": 1.0, "noise": "q_n"}},
    })


def test_node_noise_is_white_and_scaled_with_sqrt_dt(simulate):
    for dt in (1.0, 0.25):
        eng = simulate(field_and_node(), list(range(500)), saccade=Saccade(node="n", motor="u"), dt=dt)
        eng.step(1)
        assert eng.u[:, eng.slices["n"]].std() == pytest.approx(0.3 * math.sqrt(dt), rel=0.1)


def test_a_live_noise_change_applies_to_the_rest_of_the_drawn_block(simulate):
    eng = simulate(field_and_node(), [1], saccade=Saccade(node="n", motor="u"))
    eng.step(3)  # a block of 256 steps is drawn (and the next one ahead)
    eng.set_param("q_u", 0.0)
    eng.set_param("q_n", 0.0)
    before = eng.u.copy()
    eng.step(300)  # across the block boundary: the prefetched block is re-derived too
    assert np.allclose(eng.u, before, rtol=0, atol=1e-9)  # τ = 1e15: only the noise could move u
    eng.set_param("q_n", 0.3)
    eng.step(1)
    assert abs(eng.u[0, eng.slices["n"]][0] - before[0, eng.slices["n"]][0]) > 1e-6


@pytest.mark.parametrize("batch, dtype", [(1, np.float64), (3, np.float64), (1, np.float32), (3, np.float32),
                                          (20, np.float64)])
def test_the_compiled_step_is_the_numpy_step_bit_for_bit(batch, dtype):
    """A chunk takes numba_loops.py's loops (the numba back end): the same bits as numpy's, saccades included."""
    pytest.importorskip("numba")
    assert numba_backend._loops().FUSED  # rocket-fft is a dependency: float64 chunks take numba_loops.step
    model = ModelSpec.load("paper")
    stimuli = [*STIMULI, Stimulus("flow", -0.5)]

    def run(compiled: bool, chunks=(1, 254, 300, 645)):  # across noise blocks, one step and many at a time
        eng = Simulator(build(model, dtype=dtype), [3] * batch, list(range(1, batch + 1)), first_saccade=False,
                        backend="numba" if compiled else "numpy")
        eng.set_stimuli(stimuli)
        events = [ev for n in chunks for ev in eng.step(n)]
        return eng, events

    fast, fast_events = run(True)
    slow, slow_events = run(False)
    assert len([e for e in fast_events if e.offset is not None]) >= batch + 1  # saccades started and ended
    assert fast_events == slow_events
    assert np.array_equal(fast.u, slow.u) and np.array_equal(fast.fs_sum, slow.fs_sum)


def test_a_lone_trial_is_its_row_of_a_batch_bit_for_bit():
    """Same noise stream, same operations in the same order: trial k alone is row k of a batch, to the bit."""
    model = ModelSpec.load("paper")
    stimuli = [*STIMULI, Stimulus("flow", -0.5)]
    batch = Simulator(build(model), [3] * 3, [0, 1, 2], first_saccade=False)
    batch.set_stimuli(stimuli)
    batch_events = batch.step(1200)
    one = Simulator(build(model), [3], [1], first_saccade=False)
    one.set_stimuli(stimuli)
    one_events = [ev for n in (1, 254, 300, 645) for ev in one.step(n)]
    assert [e for e in batch_events if e.trial == 1] == one_events and one_events
    assert np.array_equal(batch.u[1], one.u[0]) and np.array_equal(batch.fs_sum[1], one.fs_sum[0])


def test_the_compiled_couplings_are_the_ufunc_transforms_bit_for_bit():
    """numba_loops.couplings (numpy.fft inside numba, rows in groups; what `step` and the bench's couplings
    bound use) gives the ufunc transforms' and spectral product's bits, for a chunk that is not a whole group."""
    pytest.importorskip("numba")
    cs = numba_backend._loops()
    if not cs.FUSED:
        pytest.skip("rocket-fft missing")
    model = ModelSpec.load("paper")
    eng = Simulator(build(model), [2] * 11, list(range(11)), first_saccade=False)
    eng.set_stimuli(STIMULI)
    eng.step(40)
    f = 2.0 * eng.outputs() - 1.0
    c = numpy_backend.Couple(eng.model.kernel_couplings, f, np.zeros_like(f), cs)
    c.gather()
    c.rfft(c.x, c.spec)
    cs.spectral(c.sv, *c.pairs, c.w, c.av)
    c.irfft(c.acc, c.y)
    fused = np.empty_like(c.y)
    cs.couplings(c.x, c.kc.length, *c.pairs, c.w, fused)
    assert np.abs(c.y).max() > 1e-3 and np.array_equal(fused, c.y)
