"""Simulator: a batch of trials of one compiled model, stepped by a back end chosen by name.

Why this shape (nengo's Simulator over a built Model): the model's numbers are built once (builder/) and only
read here; what changes while trials run lives here, once, for every back end: the batch state (activations,
the saccade integrator Σ f(s), who is in a saccade or done, each trial's first onset, offset, amplitude and
landing), the held stimuli (the last two rows of the simulator's own W), the noise blocks and the saccade
detector. A back end (backends/: numpy, numba, torch) integrates m steps of the batch inside the current
noise block; it keeps the activations and the integrator where it integrates them (host arrays, or tensors on
a torch device).

Noise comes from one numpy Generator per trial, seeded `default_rng([seed, trial])`, drawn in blocks of steps
ahead of use (noise/), so trial k of a batch sees exactly the noise of trial k run alone, on every back end.

The detector runs before integrating (IOWA §1.8): onset when f(r) ≥ θ_start and no saccade runs, offset when
f(r) < θ_end during one; the landing position is the centroid of f(s) at onset. It reads t = tanh(β·u/2) =
2f − 1, so f ≥ θ ⟺ t ≥ 2θ − 1 (the built model's `on` and `off`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..builder import CompiledModel, build
from ..noise import BlockNoise, make_noise
from ..spec import ModelSpec, Saccade, SpecError, Stimulus
from ..spec.model import Input
from .backends import Backend, make_backend


@dataclass(frozen=True)
class SaccadeEvent:
    """One detected saccade of one trial: onset and offset steps, IOWA amplitude and landing position."""

    trial: int
    onset: int
    offset: int | None
    amplitude: float | None
    landing: float


class Simulator:
    """A compiled model plus the state of a batch of trials, stepped by the back end named (module docstring).

    `backend`: "numpy", "numba" or "torch" (backends.BACKENDS; None: backends.default_backend(), numba where
    it is installed); `device`: the torch back end's device ("cpu", "cuda", "cuda:N").
    """

    model: CompiledModel
    noise: BlockNoise
    ext_supp: np.ndarray | None
    mem: np.ndarray | None  # memory traces, (batch, traces, samples), or None for a model without

    def __init__(self, model: CompiledModel, seeds: Sequence[int], trials: Sequence[int] | None = None,
                 first_saccade: bool = True, backend: str | None = None, device: str | None = None) -> None:
        self.first_saccade = first_saccade
        seeds = list(seeds)
        self.trial_ids = np.arange(len(seeds)) if trials is None else np.asarray(list(trials))
        if len(self.trial_ids) != len(seeds) or not seeds:
            raise ValueError("need one seed per trial and at least one trial")
        self.rngs = [np.random.default_rng([int(s), int(k)]) for s, k in zip(seeds, self.trial_ids, strict=True)]
        self.backend: Backend = make_backend(backend, self, device)
        self._check(model)
        self.model = model
        self.D = model.D  # the state's size per trial (a swapped-in model keeps the layout)
        self.W = model.W.copy()  # the model's rows, then the held stimuli's two (set_stimuli)
        self.stimuli: list[Stimulus] = []
        self.backend.load()
        self.reset()

    # ---------------------------------------------------------------- the model
    def _check(self, model: CompiledModel) -> None:
        if model.traces is not None and not self.backend.memory_traces:
            raise SpecError(f"{model.source}: the {self.backend.name} back end cannot integrate memory traces "
                            f"(traces.{', traces.'.join(model.traces.names)}): use numpy or numba")

    def swap(self, model: CompiledModel) -> None:
        """Run on `model` from now on (a rebuilt one: a live parameter change), the state kept."""
        old = self.model
        if dict(model.slices) != dict(old.slices) or model.dtype != old.dtype:
            raise SpecError(f"{model.source}: a live change cannot change the model's layout or dtype")
        self._check(model)
        self.model = model
        self.W = model.W.copy()
        self.noise.configure(model.amp, model.noise_smoothed)
        if self.mem is not None and (model.traces is None or self.mem.shape[1] != len(model.traces.names)):
            self.mem = model.traces.state(self.batch) if model.traces is not None else None
        self.backend.load()
        self.set_stimuli(self.stimuli)

    def rebuild(self) -> None:
        """Build the model again from its spec (its overrides as they are now) and swap it in, the state kept."""
        m = self.model
        self.swap(build(m.spec, m.dt, m.dtype, m.saccade, m.noise_method))

    def set_param(self, name: str, value: float) -> None:
        """Change one named parameter live: the spec re-resolves, the model rebuilds, the state stays.

        Atomic: a value the model cannot run with (e.g. a time constant of 0) is refused and changes nothing.
        """
        spec = self.model.spec
        old = spec.overrides.get(name)
        spec.set_param(name, value)
        try:
            self.rebuild()
        except (SpecError, ValueError, FloatingPointError):
            if old is None:
                spec.overrides.pop(name, None)
            else:
                spec.overrides[name] = old
            self.rebuild()
            raise

    # what callers (the runs, the service) read of the model: the interface the 2-D engine shares
    @property
    def spec(self) -> ModelSpec:
        return self.model.spec

    @property
    def slices(self) -> Mapping[str, slice]:
        return self.model.slices

    @property
    def fields(self) -> list[str]:
        return self.model.fields

    @property
    def nodes(self) -> list[str]:
        return self.model.nodes

    @property
    def inputs_spec(self) -> Mapping[str, Input]:
        return self.model.inputs

    @property
    def x_min(self) -> float:
        return self.model.x_min

    @property
    def x_max(self) -> float:
        return self.model.x_max

    @property
    def coords(self) -> np.ndarray:
        return self.model.coords

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def dt(self) -> float:
        return self.model.dt

    @property
    def dtype(self) -> type[np.floating[Any]]:
        return self.model.dtype

    @property
    def noise_method(self) -> str:
        return self.model.noise_method

    @property
    def saccade(self) -> Saccade:
        return self.model.saccade

    def steps_in(self, seconds: float) -> int:
        """The model step a sim time falls on (CompiledModel.steps_in)."""
        return self.model.steps_in(seconds)

    # ---------------------------------------------------------------- state
    @property
    def u(self) -> np.ndarray:
        """Every trial's activations, (batch, D): the back end's array itself on the host, a copy from a device."""
        return self.backend.get_u()

    @u.setter
    def u(self, value: np.ndarray) -> None:
        self.backend.set_u(np.asarray(value, self.dtype))

    @property
    def fs_sum(self) -> np.ndarray:
        """Σ t(s) = Σ (2 f(s) − 1) of every trial since its last saccade's offset (the integrator's sum)."""
        return self.backend.get_fs_sum()

    @property
    def batch(self) -> int:
        return len(self.rngs)

    def reseed(self, seeds: Sequence[int], trials: Sequence[int]) -> None:
        """Start these trials afresh on the same model: what a new Simulator of the same model, seeds and
        trials would be, without building one (a live service starts a trial every few seconds)."""
        seeds, trials = list(seeds), list(trials)
        if len(seeds) != self.batch or len(trials) != self.batch:
            raise ValueError(f"reseed needs one seed and one trial per row ({self.batch}), "
                             f"got {len(seeds)} and {len(trials)}")
        self.trial_ids = np.asarray(trials)
        self.rngs = [np.random.default_rng([int(s), int(k)]) for s, k in zip(seeds, trials, strict=True)]
        self.reset()

    def reset(self) -> None:
        """Every activation at its resting level h, step 0, no saccade, fresh noise blocks."""
        m, B = self.model, len(self.rngs)
        self.t = 0
        self.u = np.tile(m.h, (B, 1))
        self.in_sacc, self.done = np.zeros(B, bool), np.zeros(B, bool)
        self.backend.set_fs_sum(np.zeros((B, m.s_sl.stop - m.s_sl.start), m.dtype))  # Σ t(s) since the last offset
        self.onset, self.offset = np.full(B, -1), np.full(B, -1)
        self.amplitude, self.landing = np.full(B, np.nan), np.full(B, np.nan)
        self.mem = m.traces.state(B) if m.traces is not None else None  # memory traces, all 0
        self.events: list[SaccadeEvent] = []
        self._pending: dict[int, tuple[int, float]] = {}
        old = getattr(self, "noise", None)
        if old is not None and old.method == m.noise_method and len(old.rngs) == B and old.D == m.D:
            old.restart(self.rngs)  # the same buffers, already faulted in (a live trial reseeds every trial)
        else:
            self.noise = make_noise(m.noise_method, self.rngs, m.D, m.dtype)
        self.noise.configure(m.amp, m.noise_smoothed)
        self.backend.noise_changed()
        self.set_stimuli([])

    def release(self, names: Sequence[str]) -> None:
        """Set these elements of every trial back to their resting level h (a field let go of its peaks)."""
        for name in names:
            if name not in self.slices:
                raise SpecError(f"{self.model.source}: cannot release {name!r}: not an element")
        self.backend.release([self.slices[name] for name in names])

    def select(self, keep: np.ndarray) -> None:
        """Keep only the trials at `keep` (row indices); used to drop finished trials from a batch."""
        keep = np.asarray(keep, dtype=np.intp)
        self.backend.select(keep)
        for name in ("in_sacc", "done", "onset", "offset", "amplitude", "landing", "trial_ids"):
            setattr(self, name, getattr(self, name)[keep])
        self.rngs = [self.rngs[i] for i in keep]
        if self.mem is not None:
            self.mem = self.mem[keep]
        self.noise.select(keep)
        self.backend.noise_changed()
        if self.ext_supp is not None and self.ext_supp.ndim == 2:
            self.ext_supp = self.ext_supp[keep]

    @property
    def integ(self) -> np.ndarray:
        """The saccade integrator c_sacc·Σ x·f(s) of every trial since its last offset (read-only)."""
        return 0.5 * (self.fs_sum * self.model.sacc_units).sum(axis=1)  # Σ f = Σ (1 + t)/2; Σ x = 0

    def set_stimuli(self, stimuli: Sequence[Stimulus]) -> None:
        """The external input from now on: the sum of these stimuli (replacing the previous set)."""
        m = self.model
        self.stimuli = list(stimuli)
        fixed, supp = m.stimuli(self.stimuli)
        self.ext_fixed = (m.h + fixed).astype(m.dtype)
        self.ext_supp = supp.astype(m.dtype) if supp.any() else None
        self.W[-2] = self.ext_fixed * m.rate + m.W_const
        self.W[-1] = supp * m.rate
        nz = np.flatnonzero(supp)
        self.supp_cols = slice(int(nz[0]), int(nz[-1]) + 1) if nz.size else slice(0, 0)
        self.backend.inputs_changed()

    def outputs(self) -> np.ndarray:
        """σ(β·u) for every element of every trial, shape (batch, D)."""
        return 1.0 / (1.0 + np.exp(-self.model.beta * self.u))

    def activations(self, row: int = 0) -> dict[str, np.ndarray]:
        """One trial's activations by element name (fields: arrays of `samples`; nodes: 1-element arrays)."""
        u = self.backend.get_row(row)
        return {name: u[sl].copy() for name, sl in self.slices.items()}

    def memory(self, row: int = 0) -> dict[str, np.ndarray]:
        """One trial's memory traces by name (arrays of `samples`; none for a model without traces)."""
        traces = self.model.traces
        if traces is None or self.mem is None:
            return {}
        return {name: self.mem[row, k].copy() for k, name in enumerate(traces.names)}

    # ---------------------------------------------------------------- stepping
    def step(self, n: int = 1) -> list[SaccadeEvent]:
        """Advance every trial by n steps; returns the saccades that ended (or, at onset, began) meanwhile.

        The back end integrates the batch for as many steps as the current noise block lasts (the next block
        is drawn on a thread meanwhile, and one block past these n steps for the next call: noise/); events are
        put back in time order (step, onsets before offsets, row) afterwards.
        """
        tagged: list[tuple[int, int, int, SaccadeEvent]] = []
        with np.errstate(over="ignore"):  # exp overflow at very negative β·u is a harmless output of 0
            while n > 0:
                if self.noise.remaining == 0:
                    self.noise.refill(n)
                    self.backend.noise_changed()
                m = min(n, self.noise.remaining)
                self.backend.advance(m, tagged)
                self.noise.k, self.t, n = self.noise.k + m, self.t + m, n - m
        tagged.sort(key=lambda e: e[:3])
        new = [e[3] for e in tagged]
        self.events += [e for e in new if e.offset is not None]
        return new

    def saccades(self, lo: int, j: int, f: np.ndarray, pooled: np.ndarray, acc: np.ndarray, tagged: list) -> bool:
        """Step j's onsets and offsets of rows lo:lo + len(f) (f holds t; `acc` their Σ t(s), host rows; the
        gate column of `pooled` follows); whether any of them is in a saccade."""
        m, rows = self.model, f.shape[0]
        in_sacc, done = self.in_sacc[lo:lo + rows], self.done[lo:lo + rows]
        r = f[:, m.r_col]
        start = (r >= m.on) & ~in_sacc & ~done
        end = (r < m.off) & in_sacc
        if start.any() or end.any():
            self.detect(lo, self.t + j + 1, start, end, 0.5 * (1.0 + f[:, m.s_sl]), acc, tagged)
            pooled[:, -1] = ~in_sacc
        return bool(in_sacc.any())

    def detect(self, lo: int, t: int, start: np.ndarray, end: np.ndarray, fs: np.ndarray, acc: np.ndarray,
               tagged: list) -> None:
        """Onsets (landing = centroid of f(s)) and offsets (amplitude = x-weighted Σ f(s)) of rows lo + i, at
        step t; `acc` is the rows' Σ t(s), zeroed at offset."""
        m = self.model
        in_sacc, done = self.in_sacc[lo:lo + len(start)], self.done[lo:lo + len(start)]
        for i in np.flatnonzero(start):
            # math.fsum, correctly rounded, rather than a BLAS dot whose order is the CPU kernel's choice
            row, total = lo + i, math.fsum(fs[i])
            land = math.fsum(fs[i] * m.sacc_x) / total if total > 0 else float("nan")
            self._pending[int(self.trial_ids[row])] = (t, land)
            if self.onset[row] < 0:
                self.onset[row], self.landing[row] = t, land
            tagged.append((t, 0, row, SaccadeEvent(int(self.trial_ids[row]), t, None, None, land)))
        in_sacc |= start
        for i in np.flatnonzero(end):
            row = lo + i
            trial = int(self.trial_ids[row])
            amplitude = 0.5 * math.fsum(acc[i] * m.sacc_units)  # acc = Σ t = Σ (2f − 1); Σ x = 0
            t_on, land = self._pending.pop(trial, (-1, float("nan")))
            if self.offset[row] < 0:
                self.offset[row], self.amplitude[row] = t, amplitude
            tagged.append((t, 1, row, SaccadeEvent(trial, t_on, t, amplitude, land)))
            acc[i] = 0.0
        in_sacc &= ~end
        if self.first_saccade:
            done |= end
