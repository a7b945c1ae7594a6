"""The two noise methods: the spectral one keeps the convolved one's statistics; drawing ahead keeps the stream.

Why these tests: the engine replaced the noise stream (white normals convolved with G_σq, "convolved") by
smoothed noise synthesised from the few spectral modes the kernel keeps ("spectral"), which is allowed only
if the statistics stay: per-unit variance (edges included) and spatial correlation (length and shape), here
analytically and on samples. The old method must still give exactly the old numbers, so old seeds reproduce;
and a trial must give the same noise whatever batch it runs in and whatever the step requests are.
"""

import math

import numpy as np
import pytest

from deixis_fields import Simulator, build, kernels
from deixis_fields.noise import default_noise_method, make_noise
from deixis_fields.noise.spectral import NOISE_MODE_TOLERANCE, edge_envelope, mode_amplitudes
from deixis_fields.spec import ModelSpec, ProtocolSpec, Saccade
from deixis_fields.trial import TrialSetup, run_condition

N, Q = 301, 0.9
G = kernels.gauss_normalized(2.0, kernels.support_of(2.0))


def draw(method: str, trials: int, steps: int, seed: int = 3) -> np.ndarray:
    """(trials·steps, N) field noise of one smoothed field of N units with q = Q (and one white node)."""
    rngs = [np.random.default_rng([seed, k]) for k in range(trials)]
    noise = make_noise(method, rngs, N + 1, np.float64, prefetch=False)
    amp = np.full(N + 1, Q)
    noise.configure(amp, [(slice(0, N), G)])
    out = []
    left = steps
    while left:
        noise.refill(left)
        out.append(noise.block[:, :noise.n_block].copy())
        left -= noise.n_block
    return np.concatenate(out, axis=1)[..., :N].reshape(-1, N)


def old_covariance(lags: np.ndarray) -> np.ndarray:
    """Interior covariance of Q·(G ∗ ξ): Q²·Σ_j g_j g_{j+d}."""
    full = np.correlate(G, G, mode="full")
    mid = full.size // 2
    return Q**2 * np.array([full[mid + d] if mid + d < full.size else 0.0 for d in lags])


def test_spectral_covariance_is_the_convolved_one_up_to_the_dropped_modes():
    L = 320
    A = mode_amplitudes(G, L)
    lags = np.arange(0, 30)
    k = np.arange(A.size)
    w = 2 * np.pi * k / L
    cov = Q**2 * (A[0] ** 2 + 4 * (A[1:, None] ** 2 * np.cos(w[1:, None] * lags)).sum(0)) / L**2
    want = old_covariance(lags)
    assert cov[0] == pytest.approx(want[0], rel=1e-12)  # the variance exactly
    assert np.abs(cov - want).max() < 2 * NOISE_MODE_TOLERANCE * want[0]  # every lag within 0.2 % of it
    assert 2 * A.size - 1 < 0.45 * N  # and far fewer normals per field-step than the N white ones


def test_spectral_noise_samples_have_the_old_variance_edges_and_correlation_length():
    old, new = draw("convolved", 16, 256), draw("spectral", 16, 256)
    sd_old, sd_new = old.std(axis=0), new.std(axis=0)
    want = Q * math.sqrt((G**2).sum()) * edge_envelope(G, N)  # per unit, zero-padded edges lower
    assert sd_new == pytest.approx(want, rel=0.06) and sd_old == pytest.approx(want, rel=0.06)
    assert sd_new[0] < 0.85 * sd_new[N // 2]  # the edge unit sums fewer samples, as before

    def corr(x, d):
        inner = x[:, 20:-20]
        return np.corrcoef(inner[:, :-d].ravel(), inner[:, d:].ravel())[0, 1]

    lags = np.arange(1, 9)
    c_old, c_new = np.array([corr(old, d) for d in lags]), np.array([corr(new, d) for d in lags])
    analytic = old_covariance(lags) / old_covariance(np.array([0]))[0]
    assert np.abs(c_new - analytic).max() < 0.02 and np.abs(c_old - analytic).max() < 0.02

    def length(c):  # second-moment correlation length over lags 0..8
        c = np.r_[1.0, c]
        d = np.arange(c.size)
        return math.sqrt((d**2 * c).sum() / c.sum())

    assert length(c_new) == pytest.approx(length(c_old), rel=0.05)
    assert abs(new.mean()) < 0.01 and abs(np.mean(new**3)) / new.var() ** 1.5 < 0.05  # centred, symmetric


def test_spectral_noise_is_white_in_time_independent_across_fields_and_gaussian():
    """What a block's synthesis must keep beyond one step's spatial statistics (the paper's onset check)."""
    rngs = [np.random.default_rng([8, k]) for k in range(8)]
    noise = make_noise("spectral", rngs, 2 * N + 1, np.float64, prefetch=False)
    amp = np.r_[np.full(2 * N, Q), 0.05]
    noise.configure(amp, [(slice(0, N), G), (slice(N, 2 * N), G)])
    noise.refill(256)
    x = noise.block[:, :256]  # (trials, steps, D)
    a, b, node = x[..., :N], x[..., N:2 * N], x[..., -1]
    lag1 = (a[:, 1:] * a[:, :-1]).mean() / a.var()  # consecutive steps: independent
    assert abs(lag1) < 0.01
    assert abs((a * b).mean()) / a.var() < 0.01  # two fields of one trial: independent
    assert node.std() == pytest.approx(0.05, rel=0.03) and abs((node[:, 1:] * node[:, :-1]).mean()) < 0.1 * 0.05**2
    z = a[..., 20:-20] / a[..., 20:-20].std()
    assert np.mean(z**4) == pytest.approx(3.0, abs=0.05)  # Gaussian tails (float32 normals)


def test_spectral_covariance_matrix_against_the_convolved_one_edges_included():
    """The one difference: a stationary synthesis times an envelope cannot give the zero-padded edge shape.

    Within 0.2 % of the variance in the interior and for any wide projection (the field's sum, a σ = 50
    Gaussian); at the outermost ~8 units the covariance between neighbours differs by up to 8 % of the
    variance (lag-1 correlation of the edge unit 0.94 against 0.97), which this pins so it cannot grow.
    """
    L = 320
    A = mode_amplitudes(G, L)
    w = 2 * np.pi * np.arange(A.size) / L
    d = np.arange(L)
    c = Q**2 * (A[0] ** 2 + 4 * (A[1:, None] ** 2 * np.cos(w[1:, None] * d)).sum(0)) / L**2
    i = np.arange(N)
    env = edge_envelope(G, N)
    new = env[:, None] * c[(i[:, None] - i[None, :]) % L] * env[None, :]
    M = kernels.conv_matrix(G, N)
    old = Q**2 * M.T @ M
    var = old[N // 2, N // 2]
    np.testing.assert_allclose(np.diag(new), np.diag(old), rtol=1e-12)
    assert np.abs(new - old)[20:-20, 20:-20].max() < 2e-3 * var
    assert np.abs(new - old).max() < 0.08 * var
    for wv in (np.ones(N), np.exp(-0.5 * ((i - 150) / 50) ** 2), np.exp(-0.5 * ((i - 250) / 50) ** 2)):
        assert wv @ new @ wv == pytest.approx(wv @ old @ wv, rel=2e-3)


def test_the_convolved_method_is_still_the_old_stream_exactly():
    """Old seeds stay explainable: ξ = default_rng([seed, trial]) per step, field part Q·(G ∗ ξ) zero-padded."""
    got = draw("convolved", 1, 40, seed=9)
    xi = np.random.default_rng([9, 0]).standard_normal((40, N + 1))[:, :N]
    want = Q * np.array([np.convolve(row, G, mode="same") for row in xi])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_the_convolved_smoothing_compiled_and_by_numpy_are_the_same_bits():
    """The taps in space (noise/compiled.py's smooth_noise) and the numpy fallback sum the same terms in one order."""
    pytest.importorskip("numba")
    from deixis_fields.noise.compiled import smooth_noise
    from deixis_fields.noise.convolved import smooth_noise_numpy

    raw = np.random.default_rng(5).standard_normal((3, 7, 2 * N + 2))
    taps = np.array([G * Q, G * 0.4])
    fast, slow = np.zeros_like(raw), np.zeros_like(raw)
    smooth_noise(raw, fast, 1, N, taps)
    smooth_noise_numpy(raw, slow, 1, N, taps)
    assert np.array_equal(fast, slow) and not fast[..., 0].any() and not fast[..., -1].any()
    want = np.array([[np.convolve(raw[b, j, 1 + N:1 + 2 * N], G * 0.4, mode="same") for j in range(7)]
                     for b in range(3)])
    np.testing.assert_allclose(fast[..., 1 + N:1 + 2 * N], want, rtol=0, atol=1e-14)


def test_the_spectral_stream_is_float32_normals_on_the_modes():
    rngs = [np.random.default_rng([4, 2])]
    noise = make_noise("spectral", rngs, N + 1, np.float64, prefetch=False)
    noise.configure(np.full(N + 1, Q), [(slice(0, N), G)])
    noise.refill(5)
    K = mode_amplitudes(G, noise.length).size - 1
    assert noise.Z == 2 * K + 1 + 1  # the field's modes, then the node's white normal
    z = np.random.default_rng([4, 2]).standard_normal((5, noise.Z), dtype=np.float32)
    np.testing.assert_allclose(noise.block[0, :5, N], Q * z[:, -1], rtol=1e-6)


@pytest.mark.parametrize("method", ["spectral", "convolved"])
def test_a_trial_is_the_same_in_any_batch_and_draws_little_past_what_it_integrates(method):
    model, protocols = ModelSpec.load("paper"), ProtocolSpec.load("paper")
    one = [run_condition(TrialSetup(model, protocols, 6 + k, batch=1), "congruent", 1) for k in range(2)]
    eng = Simulator(build(model, saccade=Saccade(), noise_method=method), [6, 7, 6], [0, 0, 0])
    alone = Simulator(build(model, saccade=Saccade(), noise_method=method), [7], [0])
    for e in (eng, alone):
        e.set_stimuli(protocols.condition("congruent").active(1))
    for n in (3, 250, 40, 1):  # requests across block lengths (256 alone, 256//3 … in the batch)
        eng.step(n)
        alone.step(n)
        assert 0 <= alone.noise.drawn_steps - alone.t <= 2 * alone.noise.lookahead  # a block ahead at most
    np.testing.assert_allclose(eng.u[1], alone.u[0], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(eng.u[0], eng.u[2])
    if method == default_noise_method():
        batch = run_condition(TrialSetup(model, protocols, 6, batch=2), "congruent", 2)
        assert batch.onset[0] == one[0].onset[0]


def test_the_method_is_chosen_by_argument_then_environment(monkeypatch):
    model = ModelSpec.load("iowa")
    monkeypatch.delenv("DEIXIS_FIELDS_NOISE", raising=False)
    assert Simulator(build(model), [0]).noise_method == "convolved"  # the published results' method stays the default
    monkeypatch.setenv("DEIXIS_FIELDS_NOISE", "spectral")
    assert Simulator(build(model), [0]).noise_method == "spectral"
    assert Simulator(build(model), [0]).noise.Z < Simulator(build(model, noise_method="convolved"), [0]).noise.Z
    monkeypatch.setenv("DEIXIS_FIELDS_NOISE", "pink")
    with pytest.raises(ValueError, match="unknown noise method"):
        Simulator(build(model), [0])


def _no_lookahead(eng: Simulator, prefetch: bool = True) -> Simulator:
    """eng with noise drawn only within each request (the engine before the lookahead), or inline."""
    eng.noise = make_noise(eng.noise_method, eng.rngs, eng.D, eng.dtype, prefetch=prefetch, lookahead=0)
    eng.noise.configure(eng.model.amp, eng.model.noise_smoothed)
    return eng


@pytest.mark.parametrize("method", ["spectral", "convolved"])
@pytest.mark.parametrize("batch", [1, 3])
def test_drawing_ahead_gives_the_same_trials_to_the_bit(method, batch, monkeypatch):
    """The lookahead only moves when a step's noise is drawn: states and saccades are those of an engine that
    draws within each request, or inline, for requests of any length, a live change of q and spells of drawing
    when needed (no free core) included. The spells are set by the test: the engine's own switch to them reads
    the clock (a loaded machine), so it is off here, which makes the counts of steps drawn ahead exact."""
    from deixis_fields.noise import block

    monkeypatch.setattr(block, "SERIAL_WAIT_SHARE", math.inf)
    model, protocols = ModelSpec.load("paper"), ProtocolSpec.load("paper")
    seeds = [3, 4, 5][:batch]

    def make():
        eng = Simulator(build(model, saccade=protocols.saccade(), noise_method=method), seeds,
                        list(range(batch)), first_saccade=False)
        eng.set_stimuli(protocols.condition("congruent").active(1))
        return eng

    ahead, within, inline = make(), _no_lookahead(make()), _no_lookahead(make(), prefetch=False)
    assert ahead.noise.lookahead > 0
    for i, n in enumerate((25, 25, 3, 1, 250, 64, 33, 33, 300, 7)):
        if i == 5:
            for e in (ahead, within, inline):
                e.set_param("q_a", 0.7)  # the drawn-ahead steps are re-derived with the new amplitude
        if i in (2, 6):
            ahead.noise.serial_blocks = 2  # as after a drawn-ahead block found to run serially (no free core)
        for e in (ahead, within, inline):
            e.step(n)
        assert np.array_equal(ahead.u, within.u) and np.array_equal(ahead.u, inline.u), (i, n)
        assert ahead.noise.drawn_steps - ahead.t <= 2 * ahead.noise.lookahead
    assert ahead.events == within.events == inline.events
    assert ahead.noise.drawn_steps > within.noise.drawn_steps == within.t == inline.noise.drawn_steps


def test_a_layout_change_rewinds_the_drawn_ahead_stream():
    """A live change of how many numbers a step draws (a spectral σ_q) after drawing ahead: the generators go
    back to the first unused step, so the stream is the one of noise that never drew ahead."""
    G3 = kernels.gauss_normalized(3.0, kernels.support_of(3.0))

    def run(lookahead: int) -> list[np.ndarray]:
        rngs = [np.random.default_rng([8, k]) for k in range(2)]
        noise = make_noise("spectral", rngs, N + 1, np.float64, lookahead=lookahead)
        noise.configure(np.full(N + 1, Q), [(slice(0, N), G)])
        out = []
        for n, g in ((25, G), (10, G), (40, G3), (300, G3), (5, G)):
            if noise.remaining == 0 or g is not G:
                noise.configure(np.full(N + 1, Q), [(slice(0, N), g)])
            left = n
            while left:
                if noise.remaining == 0:
                    noise.refill(left)
                m = min(left, noise.remaining)
                out.append(noise.block[:, noise.k:noise.k + m].copy())
                noise.k += m
                left -= m
        noise._wait()
        return out

    ahead, within = np.concatenate(run(64), axis=1), np.concatenate(run(0), axis=1)
    assert np.array_equal(ahead, within)


def test_a_big_batch_is_drawn_on_several_threads_with_the_same_stream(monkeypatch):
    """Past PARALLEL_TRIALS trials each pool thread but one draws a range of trials (a GPU's host): the
    trials' own generators, so the same noise as one thread's."""
    from deixis_fields.noise import block as noise_mod

    model = ModelSpec.load("iowa")
    blocks = []
    for parts in (1, 3):
        monkeypatch.setattr(noise_mod, "PARALLEL_TRIALS", 4)
        monkeypatch.setattr(noise_mod, "_workers", lambda parts=parts: parts + 1)
        eng = Simulator(build(model, noise_method="spectral"), [2] * 10, first_saccade=False)
        assert len(eng.noise._parts()) == parts
        eng.step(2 * eng.noise.C)  # the second block was drawn ahead, by `parts` threads
        blocks.append((eng.noise.block.copy(), eng.u.copy()))
    assert np.array_equal(blocks[0][0], blocks[1][0]) and np.array_equal(blocks[0][1], blocks[1][1])


def test_a_huge_batch_keeps_its_blocks_in_memory():
    """A GPU's batch of 100,000 trials: blocks of fewer than 8 steps, so each raw block stays near 1 GB."""
    from deixis_fields.noise import MAX_BLOCK_BYTES, block_steps

    assert block_steps(1, 1207) == 256 and block_steps(1000, 1207) == 8  # as before at the CPU's batches
    assert block_steps(100_000, 1207) == 1 and block_steps(20_000, 1207) * 20_000 * 1207 * 8 <= MAX_BLOCK_BYTES
