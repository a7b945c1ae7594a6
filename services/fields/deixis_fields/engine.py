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

Noise comes from one numpy Generator per trial, seeded `default_rng([seed, trial])`, drawn in blocks of steps
ahead of use (noise.py; `noise_method` "convolved", the default and the method of every published result, or
"spectral", a faster synthesis from the kept modes, selectable: its onsets agree with convolved's over seeds
1-7 (the first two seeds' slower incongruent onsets were scatter; docs/results/fields-speed.md), but tests of
other parts pin particular convolved trials, so it is not yet the default), so trial k of a batch sees exactly the noise
of trial k run alone: a batch is a loop, integrated in chunks of ROWS trials so that each chunk's arrays stay
in cache. The step itself is dynamics.py.

Which noise method: the `noise_method` argument, else the model file's `noise_method` key (where the spec
admits one), else the environment's DEIXIS_FIELDS_NOISE, else "convolved"; `Engine.noise_method` says which
one ran, so a result can name it and a seed stays explainable (DEIXIS_FIELDS_NOISE=spectral selects the new
one).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .builder import MS_PER_S, STEP_MS, CompiledModel, build
from .dynamics import Dynamics, SaccadeEvent
from .noise import NOISE_METHODS, BlockNoise, default_noise_method, make_noise
from .protocol import Saccade, Stimulus
from .spec import ModelSpec, SpecError

__all__ = ["MS_PER_S", "NOISE_CHUNK_STEPS", "NOISE_METHODS", "ROWS", "STEP_MS", "Engine", "SaccadeEvent",
           "default_noise_method"]


NOISE_CHUNK_STEPS = 8  # the smallest noise block (noise.py draws larger blocks for small batches)
ROWS = 32  # trials integrated together: a chunk's transforms stay in cache (128 rows ran 1.1-1.2x slower)


class Engine(Dynamics):
    """A compiled model plus the state of a batch of trials (see the module docstring for the step)."""

    noise: BlockNoise
    dtype: type[np.floating[Any]]
    ext_supp: np.ndarray | None
    MEMORY_TRACES = True  # whether this back end steps memory traces (traces.py); one that cannot refuses them
    # what compile() takes from the built model (builder/model.py: CompiledModel)
    built: CompiledModel
    n: int
    x_min: float
    x_max: float
    coords: np.ndarray
    fields: list[str]
    nodes: list[str]
    node_idx: np.ndarray
    rate: np.ndarray
    h: np.ndarray
    beta: np.ndarray
    neg_beta: np.ndarray
    amp: np.ndarray
    noise_smoothed: list[tuple[slice, np.ndarray]]
    convs: list[tuple[str, str, np.ndarray, np.ndarray | None]]
    node_w: np.ndarray
    sum_w: np.ndarray
    pool_w: np.ndarray
    W_const: np.ndarray
    fft_len: int

    def __init__(self, spec: ModelSpec, seeds: Sequence[int], trials: Sequence[int] | None = None,
                 saccade: Saccade | None = None, first_saccade: bool = True, dt: float = STEP_MS,
                 dtype: type = np.float64, noise_method: str | None = None) -> None:
        self.spec, self.dt, self.dtype = spec, float(dt), dtype
        self.noise_method = noise_method or default_noise_method(spec)
        if self.noise_method not in NOISE_METHODS:
            raise SpecError(f"unknown noise method {self.noise_method!r} (known: {', '.join(NOISE_METHODS)})")
        self.saccade = saccade or Saccade()
        self.first_saccade = first_saccade
        seeds = list(seeds)
        self.trial_ids = np.arange(len(seeds)) if trials is None else np.asarray(list(trials))
        if len(self.trial_ids) != len(seeds) or not seeds:
            raise ValueError("need one seed per trial and at least one trial")
        self.rngs = [np.random.default_rng([int(s), int(k)]) for s, k in zip(seeds, self.trial_ids, strict=True)]
        self.compile()
        self.reset()

    # ---------------------------------------------------------------- build
    def _layout(self) -> None:
        self.compile()

    def steps_in(self, seconds: float) -> int:
        """The model step a sim time falls on (step 0 at time 0): round(seconds · 1000 / Δt)."""
        return self.built.steps_in(seconds)

    def index_of(self, position: float) -> float:
        """Fractional sample index of a position in model coordinates."""
        return self.built.index_of(position)

    def compile(self) -> None:
        """Build the spec into a CompiledModel (builder/) and take its arrays; the state is kept (live change)."""
        self.built = m = build(self.spec, self.dt, self.dtype, self.saccade, self.noise_method)
        self.model, self.inputs_spec = m.declared, m.inputs
        for name in ("n", "x_min", "x_max", "coords", "slices", "D", "fields", "nodes", "node_idx", "rate",
                     "decay", "h", "beta", "neg_beta", "half_beta", "amp", "noise_smoothed", "convs", "node_w",
                     "sum_w", "pool_starts", "pool_w", "W_const", "fft_len", "kernel_couplings", "traces",
                     "sacc_x", "sacc_units"):
            setattr(self, name, getattr(m, name))
        self.W = m.W.copy()
        if getattr(self, "noise", None) is not None:
            self.noise.configure(self.amp, self.noise_smoothed)
        if self.traces is not None and not self.MEMORY_TRACES:
            raise SpecError(f"{self.spec.source}: {type(self).__name__} cannot integrate memory traces "
                            f"(traces.{', traces.'.join(self.traces.names)}): use the numpy engine")
        mem = getattr(self, "mem", None)
        if mem is not None and (self.traces is None or mem.shape[1] != len(self.traces.names)):
            self.mem = self.traces.state(self.batch) if self.traces is not None else None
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
    def reseed(self, seeds: Sequence[int], trials: Sequence[int]) -> None:
        """Start these trials afresh on the compiled coefficients: what a new Engine of the same spec, seeds and
        trials would be, without compiling again (a live service starts a trial every few seconds)."""
        seeds, trials = list(seeds), list(trials)
        if len(seeds) != self.batch or len(trials) != self.batch:
            raise ValueError(f"reseed needs one seed and one trial per row ({self.batch}), "
                             f"got {len(seeds)} and {len(trials)}")
        self.trial_ids = np.asarray(trials)
        self.rngs = [np.random.default_rng([int(s), int(k)]) for s, k in zip(seeds, trials, strict=True)]
        self.reset()

    def reset(self) -> None:
        """Every activation at its resting level h, step 0, no saccade, fresh noise blocks."""
        B = len(self.rngs)
        self.t = 0
        self.u = np.tile(self.h, (B, 1))
        self.in_sacc, self.done = np.zeros(B, bool), np.zeros(B, bool)
        s_sl = self.slices[self.saccade.motor]
        self.fs_sum = np.zeros((B, s_sl.stop - s_sl.start), self.dtype)  # Σ f(s) since the last offset
        self.onset, self.offset = np.full(B, -1), np.full(B, -1)
        self.amplitude, self.landing = np.full(B, np.nan), np.full(B, np.nan)
        self.mem = self.traces.state(B) if self.traces is not None else None  # memory traces, all 0
        self.events: list[SaccadeEvent] = []
        self._pending: dict[int, tuple[int, float]] = {}
        old = getattr(self, "noise", None)
        if old is not None and old.method == self.noise_method and len(old.rngs) == B and old.D == self.D:
            old.restart(self.rngs)  # the same buffers, already faulted in (a live trial reseeds every trial)
        else:
            self.noise = make_noise(self.noise_method, self.rngs, self.D, self.dtype)
        self.noise.configure(self.amp, self.noise_smoothed)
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
        for name in ("u", "in_sacc", "done", "fs_sum", "onset", "offset", "amplitude", "landing", "trial_ids"):
            setattr(self, name, getattr(self, name)[keep])
        self.rngs = [self.rngs[i] for i in keep]
        if self.mem is not None:
            self.mem = self.mem[keep]
        self.noise.select(keep)
        if self.ext_supp is not None and self.ext_supp.ndim == 2:
            self.ext_supp = self.ext_supp[keep]

    @property
    def batch(self) -> int:
        return len(self.rngs)

    @property
    def integ(self) -> np.ndarray:
        """The saccade integrator c_sacc·Σ x·f(s) of every trial since its last offset (read-only)."""
        return 0.5 * (self.fs_sum * self.sacc_units).sum(axis=1)  # Σ f = Σ (1 + t)/2, and Σ x = 0 over the field

    def set_stimuli(self, stimuli: Sequence[Stimulus]) -> None:
        """The external input from now on: the sum of these stimuli (replacing the previous set)."""
        self.stimuli = list(stimuli)
        fixed, supp = self.built.stimuli(self.stimuli)
        self.ext_fixed = (self.h + fixed).astype(self.dtype)
        self.ext_supp = supp.astype(self.dtype) if supp.any() else None
        self.W[-2] = self.ext_fixed * self.rate + self.W_const
        self.W[-1] = supp * self.rate
        nz = np.flatnonzero(supp)
        self.supp_cols = slice(int(nz[0]), int(nz[-1]) + 1) if nz.size else slice(0, 0)

    def outputs(self) -> np.ndarray:
        """σ(β·u) for every element of every trial, shape (batch, D)."""
        return 1.0 / (1.0 + np.exp(-self.beta * self.u))

    def activations(self, row: int = 0) -> dict[str, np.ndarray]:
        """One trial's activations by element name (fields: arrays of `samples`; nodes: 1-element arrays)."""
        return {name: self.u[row, sl].copy() for name, sl in self.slices.items()}

    def memory(self, row: int = 0) -> dict[str, np.ndarray]:
        """One trial's memory traces by name (arrays of `samples`; none for a model without traces)."""
        if self.traces is None or self.mem is None:
            return {}
        return {name: self.mem[row, k].copy() for k, name in enumerate(self.traces.names)}

    # ---------------------------------------------------------------- dynamics (dynamics.py)
    def _advance(self, m: int, tagged: list) -> None:
        """m steps of the whole batch, within the current noise block, chunk by chunk."""
        for lo in range(0, self.batch, ROWS):
            self._steps(lo, min(self.batch, lo + ROWS), m, tagged)
