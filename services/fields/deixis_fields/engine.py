"""The dynamic field engine: fields and nodes of a model file, integrated over a batch of trials at once.

Why this shape: the IOWA appendix's complaints about COSIVINA (implicit update order, one Python dispatch per
element, no batch axis) are answered by compiling the model into a handful of arrays. All elements live in one
state vector of D = Σ sizes per trial (fields first, then nodes), so each step is a few whole-array operations:

1. outputs f = σ(β·u) for every element at once;
2. the saccade detector reads f(r) and f(s) (before integrating, as in IOWA);
3. inputs: h + timed stimuli (gated off during a saccade where declared) + node → field patterns, node → node
   weights, global terms and field → node sums (one pooling of the outputs, one product) + every kernel
   coupling, by zero-padded FFT (spectra.py);
4. states: u += Δt/τ·(−u + inputs) + q·√Δt·ξ for nodes, q·√Δt·(G_σq ∗ ξ) for smoothed fields.

Noise comes from one numpy Generator per trial, seeded `default_rng([seed, trial])`, drawn and smoothed in
blocks of steps ahead of use (noise.py), so trial k of a batch sees exactly the noise of trial k run alone: a
batch is a loop, integrated in chunks of ROWS trials so that each chunk's arrays stay in cache.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from . import kernels
from .noise import NoiseBlocks
from .protocol import Saccade, Stimulus
from .spec import ModelSpec, SpecError
from .spectra import KernelCouplings, compile_spectra, noise_spectra

NOISE_CHUNK_STEPS = 8  # the smallest noise block (noise.py draws larger blocks for small batches)
ROWS = 128  # trials integrated together: a chunk's working set stays in cache (a batch is a loop over chunks)


@dataclass(frozen=True)
class SaccadeEvent:
    """One detected saccade of one trial: onset and offset steps, IOWA amplitude and landing position."""

    trial: int
    onset: int
    offset: int | None
    amplitude: float | None
    landing: float


class Engine:
    """A compiled model plus the state of a batch of trials (see the module docstring for the step)."""

    def __init__(self, spec: ModelSpec, seeds: Sequence[int], trials: Sequence[int] | None = None,
                 saccade: Saccade | None = None, first_saccade: bool = True, dt: float = 1.0,
                 dtype: type = np.float64) -> None:
        self.spec, self.dt, self.dtype = spec, float(dt), dtype
        self.saccade = saccade or Saccade()
        self.first_saccade = first_saccade
        seeds = list(seeds)
        self.trial_ids = np.arange(len(seeds)) if trials is None else np.asarray(list(trials))
        if len(self.trial_ids) != len(seeds) or not seeds:
            raise ValueError("need one seed per trial and at least one trial")
        self.rngs = [np.random.default_rng([int(s), int(k)]) for s, k in zip(seeds, self.trial_ids, strict=True)]
        self._layout()
        self.compile()
        self.reset()

    # ---------------------------------------------------------------- build
    def _layout(self) -> None:
        res = self.spec.resolve()
        self.n = int(res["space"]["samples"])
        self.x_min, self.x_max = float(res["space"]["min"]), float(res["space"]["max"])
        self.coords = np.linspace(self.x_min, self.x_max, self.n)
        self.slices: dict[str, slice] = {}
        start = 0
        # fields first, then nodes: the field block reshapes to (batch, fields, samples) for the sums
        ordered = sorted(res["elements"].items(), key=lambda kv: kv[1]["kind"] != "field")
        for name, el in ordered:
            size = self.n if el["kind"] == "field" else 1
            self.slices[name] = slice(start, start + size)
            start += size
        self.D = start
        self.fields = [k for k, e in res["elements"].items() if e["kind"] == "field"]
        self.nodes = [k for k, e in res["elements"].items() if e["kind"] == "node"]
        self.node_idx = np.array([self.slices[k].start for k in self.nodes], dtype=np.intp)
        for role in ("node", "motor"):
            name = getattr(self.saccade, role)
            if name not in self.slices:
                raise SpecError(f"{self.spec.source}: saccade.{role} {name!r} is not an element")

    def index_of(self, position: float) -> float:
        """Fractional sample index of a position in model coordinates."""
        return (position - self.x_min) / (self.x_max - self.x_min) * (self.n - 1)

    def compile(self) -> None:
        """Resolve the spec's numbers into the coefficient arrays; the state is kept (live parameter change)."""
        res = self.spec.resolve()
        dt, D, n = self.dt, self.D, self.n
        self.inputs_spec = res["inputs"]
        tau, h, beta, amp = (np.zeros(D) for _ in range(4))
        smoothed: list[tuple[str, np.ndarray]] = []  # field, σ_q kernel
        for name, el in res["elements"].items():
            sl = self.slices[name]
            if not el["tau"] >= dt:  # Euler is stable only for Δt/τ <= 1 (NaN fails too)
                raise SpecError(f"{self.spec.source}: elements.{name}.tau must be >= the time step {dt:g}, "
                                f"got {el['tau']!r}")
            tau[sl], h[sl], beta[sl] = el["tau"], el["h"], el["beta"]
            q = el.get("noise", 0.0) * math.sqrt(dt)
            sigma = el.get("noise_sigma", 0.0) if el["kind"] == "field" else 0.0
            if sigma > 0 and q:
                smoothed.append((name, kernels.gauss_normalized(sigma, kernels.support_of(sigma))))
            amp[sl] = q  # every step adds q·√Δt·ξ (nodes, unsmoothed fields) or q·√Δt·(G ∗ ξ)
        self.rate = (dt / tau).astype(self.dtype)
        self.h, self.beta, self.amp = h.astype(self.dtype), beta.astype(self.dtype), amp.astype(self.dtype)
        self.neg_beta = (-beta).astype(self.dtype)
        self.noise_length, self.noise_smooth = noise_spectra(smoothed, self.slices, n, self.dtype)
        if getattr(self, "noise", None) is not None:
            self.noise.configure(self.amp, self.noise_smooth, self.noise_length)
        convs: list[tuple[str, str, np.ndarray, np.ndarray | None]] = []
        sums = np.zeros((len(self.fields), D))  # Σ f(field) -> global terms and field -> node sums
        node_w = np.zeros((len(self.nodes), D))
        for c in res["couplings"]:
            src, tgt, kind = c["source"], c["target"], c["kind"]
            if kind == "kernel":
                k = kernels.mexican_hat(c.get("c_exc", 0.0), c.get("sigma_exc", 0.0), c.get("c_inh", 0.0),
                                        c.get("sigma_inh", 0.0),
                                        int(c["support"]) if "support" in c else None)
                mask = kernels.foveal_mask(n, c["mask_sigma"]) if c.get("mask_sigma", 0.0) > 0 else None
                convs.append((src, tgt, k, mask))
                if c.get("c_glob", 0.0):
                    if mask is not None:
                        raise SpecError(f"{self.spec.source}: a masked kernel coupling cannot have c_glob")
                    sums[self.fields.index(src), self.slices[tgt]] -= c["c_glob"]
            elif kind == "sum":
                sums[self.fields.index(src), self.slices[tgt]] += c["weight"]
            elif kind == "pattern":
                centre = self.index_of(c["position"]) if "position" in c else (n - 1) / 2
                node_w[self.nodes.index(src), self.slices[tgt]] += kernels.pattern(
                    n, c.get("offset", 0.0), c.get("amplitude", 0.0), c.get("sigma", 0.0), centre)
            else:
                node_w[self.nodes.index(src), self.slices[tgt]] += c["weight"]
        self.node_w = node_w.astype(self.dtype)
        self.sum_w = sums.astype(self.dtype)
        # one product for both: [Σ f of each field | f of each node] (a reduceat of the state) · [sum_w; node_w]
        self.pool_starts = np.array([self.slices[k].start for k in self.fields] + list(self.node_idx), np.intp)
        self.pool_w = np.vstack([sums, node_w]).astype(self.dtype)
        self.convs = convs
        sp = compile_spectra(convs, self.slices, n, self.dtype)
        self.fft_len, self.kernel_couplings = sp.length, KernelCouplings(sp, n, self.dtype)
        self.sacc_x = self.coords.astype(self.dtype)
        self.sacc_units = kernels.offsets(n).astype(self.dtype) * self.saccade.gain
        if getattr(self, "stimuli", None) is not None:
            self.set_stimuli(self.stimuli)

    def set_param(self, name: str, value: float) -> None:
        """Change one named parameter live: the spec re-resolves, coefficients recompile, state stays.

        Atomic: a value the model cannot run with (e.g. a time constant of 0) is refused and changes nothing.
        """
        old = self.spec.overrides.get(name)
        self.spec.set_param(name, value)
        try:
            self.compile()
        except (SpecError, ValueError, FloatingPointError):
            if old is None:
                self.spec.overrides.pop(name, None)
            else:
                self.spec.overrides[name] = old
            self.compile()
            raise

    # ---------------------------------------------------------------- state
    def reset(self) -> None:
        """Every activation at its resting level h, step 0, no saccade, fresh noise blocks."""
        B = len(self.rngs)
        self.t = 0
        self.u = np.tile(self.h, (B, 1))
        self.in_sacc, self.done, self.integ = np.zeros(B, bool), np.zeros(B, bool), np.zeros(B, self.dtype)
        self.onset, self.offset = np.full(B, -1), np.full(B, -1)
        self.amplitude, self.landing = np.full(B, np.nan), np.full(B, np.nan)
        self.events: list[SaccadeEvent] = []
        self._pending: dict[int, tuple[int, float]] = {}
        self.noise = NoiseBlocks(self.rngs, self.D, self.dtype)
        self.noise.configure(self.amp, self.noise_smooth, self.noise_length)
        self.set_stimuli([])

    def release(self, names: Sequence[str]) -> None:
        """Set these elements of every trial back to their resting level h (a field let go of its peaks)."""
        for name in names:
            if name not in self.slices:
                raise SpecError(f"{self.spec.source}: cannot release {name!r}: not an element")
            sl = self.slices[name]
            self.u[:, sl] = self.h[sl]

    def select(self, keep: np.ndarray) -> None:
        """Keep only the trials at `keep` (row indices); used to drop finished trials from a batch."""
        keep = np.asarray(keep, dtype=np.intp)
        for name in ("u", "in_sacc", "done", "integ", "onset", "offset", "amplitude", "landing", "trial_ids"):
            setattr(self, name, getattr(self, name)[keep])
        self.rngs = [self.rngs[i] for i in keep]
        self.noise.select(keep)
        if self.ext_supp is not None and self.ext_supp.ndim == 2:
            self.ext_supp = self.ext_supp[keep]

    @property
    def batch(self) -> int:
        return len(self.rngs)

    def set_stimuli(self, stimuli: Sequence[Stimulus]) -> None:
        """The external input from now on: the sum of these stimuli (replacing the previous set)."""
        self.stimuli = list(stimuli)
        fixed, supp = np.zeros(self.D), np.zeros(self.D)
        for s in self.stimuli:
            if s.input not in self.inputs_spec:
                raise SpecError(f"{self.spec.source}: unknown input {s.input!r} "
                                f"(known: {', '.join(self.inputs_spec)})")
            c = self.inputs_spec[s.input]
            sl = self.slices[c["target"]]
            size = sl.stop - sl.start
            if c["shape"] == "level" or size == 1:
                pat = np.full(size, s.amplitude * c.get("amplitude", 1.0))
            elif c["shape"] == "gauss":
                pat = kernels.gauss_stimulus(size, s.amplitude * c["amplitude"], c["sigma"],
                                             self.index_of(s.position))
            else:
                smooth = c.get("c_smooth", 1.0) * kernels.gauss_normalized(
                    c.get("sigma_smooth", 0.0), int(c.get("support", kernels.support_of(c.get("sigma_smooth", 0)))))
                pat = kernels.box_stimulus(size, round(self.index_of(s.position)), s.width, s.amplitude, smooth)
            (supp if c.get("suppress_in_saccade", False) else fixed)[sl] += pat
        self.ext_fixed = (self.h + fixed).astype(self.dtype)
        self.ext_supp = supp.astype(self.dtype) if supp.any() else None
        nz = np.flatnonzero(supp)
        self.supp_cols = slice(int(nz[0]), int(nz[-1]) + 1) if nz.size else slice(0, 0)

    def outputs(self) -> np.ndarray:
        """σ(β·u) for every element of every trial, shape (batch, D)."""
        return 1.0 / (1.0 + np.exp(-self.beta * self.u))

    def activations(self, row: int = 0) -> dict[str, np.ndarray]:
        """One trial's activations by element name (fields: arrays of `samples`; nodes: 1-element arrays)."""
        return {name: self.u[row, sl].copy() for name, sl in self.slices.items()}

    # ---------------------------------------------------------------- dynamics
    def step(self, n: int = 1) -> list[SaccadeEvent]:
        """Advance every trial by n steps; returns the saccades that ended (or, at onset, began) meanwhile.

        The batch is integrated in chunks of ROWS trials, each for as many steps as the current noise block
        lasts; events are put back in time order (step, onsets before offsets, row) afterwards.
        """
        tagged: list[tuple[int, int, int, SaccadeEvent]] = []
        with np.errstate(over="ignore"):  # exp overflow at very negative β·u is a harmless output of 0
            while n > 0:
                if self.noise.remaining == 0:
                    self._refill()
                m = min(n, self.noise.remaining)
                self._advance(m, tagged)
                self.noise.k, self.t, n = self.noise.k + m, self.t + m, n - m
        tagged.sort(key=lambda e: e[:3])
        new = [e[3] for e in tagged]
        self.events += [e for e in new if e.offset is not None]
        return new

    def _refill(self) -> None:
        """Make the next noise block current (a back end that keeps it elsewhere copies it there too)."""
        self.noise.refill()

    def _advance(self, m: int, tagged: list) -> None:
        """m steps of the whole batch, within the current noise block, chunk by chunk."""
        for lo in range(0, self.batch, ROWS):
            self._steps(lo, min(self.batch, lo + ROWS), m, tagged)

    def _steps(self, lo: int, hi: int, m: int, tagged: list) -> None:
        """m steps of the trials in rows lo:hi (views of the batch state: every update is in place)."""
        r_col, s_sl = self.slices[self.saccade.node].start, self.slices[self.saccade.motor]
        on, off = self.saccade.onset, self.saccade.offset
        u, in_sacc, done, integ = self.u[lo:hi], self.in_sacc[lo:hi], self.done[lo:hi], self.integ[lo:hi]
        block, k0 = self.noise.block[lo:hi], self.noise.k
        f, inp = np.empty((hi - lo, self.D), self.dtype), np.empty((hi - lo, self.D), self.dtype)
        any_sacc, supp, cols = bool(in_sacc.any()), self.ext_supp, self.supp_cols
        for j in range(m):
            np.multiply(u, self.neg_beta, out=f)
            np.exp(f, out=f)
            f += 1.0
            np.reciprocal(f, out=f)
            r, fs = f[:, r_col], f[:, s_sl]
            if any_sacc or r.max() >= on:
                start = (r >= on) & ~in_sacc & ~done
                end = (r < off) & in_sacc
                if start.any() or end.any():
                    self._detect(lo, self.t + j + 1, start, end, fs, in_sacc, done, integ, tagged)
                any_sacc = bool(in_sacc.any())
            integ += fs @ self.sacc_units
            pooled = np.add.reduceat(f, self.pool_starts, axis=1)
            if hi - lo == 1:
                np.matmul(pooled, self.pool_w, out=inp)
            else:  # not BLAS: with its threads unset, OpenBLAS makes this (rows × 7 × D) product 10-50x slower
                np.einsum("bk,kd->bd", pooled, self.pool_w, out=inp)
            inp += self.ext_fixed
            if supp is not None:
                if not any_sacc:
                    inp[:, cols] += supp[cols]
                elif not in_sacc.all():
                    inp[:, cols] += (~in_sacc)[:, None] * supp[cols]
            self.kernel_couplings.add_to(f, inp)
            inp -= u
            inp *= self.rate
            inp += block[:, k0 + j]
            u += inp

    def _detect(self, lo: int, t: int, start: np.ndarray, end: np.ndarray, fs: np.ndarray, in_sacc: np.ndarray,
                done: np.ndarray, integ: np.ndarray, tagged: list) -> None:
        """Onsets (landing = centroid of f(s)) and offsets (amplitude = the integrator) of rows lo + i."""
        for i in np.flatnonzero(start):
            row, total = lo + i, fs[i].sum()
            land = float(fs[i] @ self.sacc_x / total) if total > 0 else float("nan")
            self._pending[int(self.trial_ids[row])] = (t, land)
            if self.onset[row] < 0:
                self.onset[row], self.landing[row] = t, land
            tagged.append((t, 0, row, SaccadeEvent(int(self.trial_ids[row]), t, None, None, land)))
        in_sacc |= start
        for i in np.flatnonzero(end):
            row = lo + i
            trial = int(self.trial_ids[row])
            t_on, land = self._pending.pop(trial, (-1, float("nan")))
            if self.offset[row] < 0:
                self.offset[row], self.amplitude[row] = t, float(integ[i])
            tagged.append((t, 1, row, SaccadeEvent(trial, t_on, t, float(integ[i]), land)))
            integ[i] = 0.0
        in_sacc &= ~end
        if self.first_saccade:
            done |= end
