"""build(spec) -> CompiledModel: a model file's numbers resolved, once, into the arrays a simulator only reads.

Why a build step apart from the simulator (nengo's Network -> Model -> Simulator): the IOWA appendix's complaints
about COSIVINA (implicit update order, one Python dispatch per element, no batch axis) are answered by compiling
the model into a handful of arrays. All elements live in one state vector of D = Σ sizes per trial (fields
first, then nodes), so each step is a few whole-array operations:

1. outputs f = σ(β·u) for every element at once;
2. the saccade detector reads f(r) and f(s) (before integrating, as in IOWA);
3. inputs: h + timed stimuli (gated off during a saccade where declared) + node → field patterns, node → node
   weights, global terms and field → node sums (one pooling of the outputs, one product) + every kernel
   coupling, by zero-padded FFT (spectra.py);
4. states: u += Δt/τ·(−u + inputs) + q·√Δt·ξ for nodes, q·√Δt·(G_σq ∗ ξ) for smoothed fields.

What is built here is everything that follows from the spec, the time step, the dtype and the saccade rule:
the layout (slices), the coefficient arrays with Δt/τ folded in, the kernel spectra, the memory traces, the
detector's constants. It is frozen: a live `params set` builds a new one and the simulator swaps it in, keeping
its state (Simulator.swap). What changes while a trial runs (the held stimuli, the state, the noise) is the
simulator's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import kernels
from ..noise import NOISE_METHODS, default_noise_method
from ..spec import ModelSpec, Saccade, SpecError, Stimulus
from ..spec.model import (
    BoxInput,
    GaussInput,
    Input,
    KernelCoupling,
    LevelInput,
    Model,
    PatternCoupling,
    PreshapeCoupling,
    ScalarCoupling,
    SumCoupling,
)
from ..spectra import KernelCouplings, compile_spectra
from .traces import Traces, compile_traces

# The time step, in one place: a step is STEP_MS ms of the robot's sim time. Every τ of a model file and every
# protocol time is in these steps (1 ms, as in IOWA); the driver maps sim seconds to steps by steps_in.
STEP_MS = 1.0
MS_PER_S = 1000.0


@dataclass(frozen=True, eq=False)
class CompiledModel:
    """A model file built for one time step, dtype and saccade rule: what every step reads, nothing it writes.

    The arrays are the model's; the simulator keeps its own copy of `W` (its last two rows hold the stimuli it
    is given). The step works on t = tanh(β·u/2) = 2f − 1, so every linear use of f takes t with half the
    weight plus a constant: W = [pool_w/2; (h + stimuli) + the constant parts; gated stimuli] · Δt/τ (the
    last two rows 0 here), kernel spectra × Δt/τ / 2.
    """

    spec: ModelSpec
    declared: Model  # the spec's elements, inputs and couplings as read (model.py)
    dt: float
    dtype: type[np.floating[Any]]
    noise_method: str
    saccade: Saccade
    # layout: fields first, then nodes, so the field block reshapes to (batch, fields, samples)
    n: int
    x_min: float
    x_max: float
    coords: np.ndarray
    slices: Mapping[str, slice]
    D: int
    fields: list[str]
    nodes: list[str]
    node_idx: np.ndarray
    # coefficients (Δt/τ folded in where the step uses them so)
    rate: np.ndarray
    decay: np.ndarray
    h: np.ndarray
    beta: np.ndarray
    neg_beta: np.ndarray
    half_beta: np.ndarray
    amp: np.ndarray
    noise_smoothed: list[tuple[slice, np.ndarray]]  # (field, its σ_q kernel) per smoothed field
    convs: list[tuple[str, str, np.ndarray, np.ndarray | None]]  # (source, target, kernel, source mask)
    node_w: np.ndarray
    sum_w: np.ndarray
    pool_starts: np.ndarray
    pool_w: np.ndarray
    W: np.ndarray
    W_const: np.ndarray
    fft_len: int
    kernel_couplings: KernelCouplings
    traces: Traces | None
    # the detector's constants: on t = 2f − 1, f ≥ θ ⟺ t ≥ 2θ − 1
    r_col: int  # the saccade node's column
    s_sl: slice  # the motor field's columns
    on: float
    off: float
    sacc_x: np.ndarray
    sacc_units: np.ndarray

    @property
    def source(self) -> str:
        return self.spec.source

    @property
    def inputs(self) -> Mapping[str, Input]:
        return self.declared.inputs

    def steps_in(self, seconds: float) -> int:
        """The model step a sim time falls on (step 0 at time 0): round(seconds · 1000 / Δt)."""
        return round(seconds * MS_PER_S / self.dt)

    def index_of(self, position: float) -> float:
        """Fractional sample index of a position in model coordinates."""
        return (position - self.x_min) / (self.x_max - self.x_min) * (self.n - 1)

    def stimuli(self, stimuli: Sequence[Stimulus]) -> tuple[np.ndarray, np.ndarray]:
        """The external input of these stimuli over the state: (always on, gated off during a saccade)."""
        fixed, supp = np.zeros(self.D), np.zeros(self.D)
        inputs = self.declared.inputs
        for s in stimuli:
            if s.input not in inputs:
                raise SpecError(f"{self.source}: unknown input {s.input!r} (known: {', '.join(inputs)})")
            c = inputs[s.input]
            sl = self.slices[c.target]
            size = sl.stop - sl.start
            if isinstance(c, LevelInput) or size == 1:
                pat = np.full(size, s.amplitude * (c.amplitude if isinstance(c, GaussInput) else 1.0))
            elif isinstance(c, GaussInput):
                pat = kernels.gauss_stimulus(size, s.amplitude * c.amplitude, c.sigma, self.index_of(s.position))
            elif isinstance(c, BoxInput):
                support = c.support if c.support is not None else kernels.support_of(c.sigma_smooth)
                smooth = c.c_smooth * kernels.gauss_normalized(c.sigma_smooth, support)
                pat = kernels.box_stimulus(size, round(self.index_of(s.position)), s.width, s.amplitude, smooth)
            else:  # an input shape model.py declares but the build does not draw
                raise SpecError(f"{self.source}: cannot draw a {c.SHAPE!r} input")
            (supp if c.suppress_in_saccade else fixed)[sl] += pat
        return fixed, supp


def build(spec: ModelSpec, dt: float = STEP_MS, dtype: type = np.float64, saccade: Saccade | None = None,
          noise_method: str | None = None) -> CompiledModel:
    """The spec's numbers resolved into the coefficient arrays (SpecError naming what cannot be built).

    `noise_method`: one of NOISE_METHODS, else default_noise_method(spec); `saccade`: the protocol's saccade
    rule (which node and field, thresholds, gain), else the default one.
    """
    dt, saccade = float(dt), saccade or Saccade()
    noise_method = noise_method or default_noise_method(spec)
    if noise_method not in NOISE_METHODS:
        raise SpecError(f"unknown noise method {noise_method!r} (known: {', '.join(NOISE_METHODS)})")
    model = spec.model()
    n = model.space.samples
    x_min, x_max = model.space.min, model.space.max
    slices: dict[str, slice] = {}
    start = 0
    # fields first, then nodes: the field block reshapes to (batch, fields, samples) for the sums
    for name, el in sorted(model.elements.items(), key=lambda kv: not kv[1].is_field):
        size = n if el.is_field else 1
        slices[name] = slice(start, start + size)
        start += size
    D = start
    fields = [k for k, e in model.elements.items() if e.is_field]
    nodes = [k for k, e in model.elements.items() if not e.is_field]
    node_idx = np.array([slices[k].start for k in nodes], dtype=np.intp)
    for role in ("node", "motor"):
        name = getattr(saccade, role)
        if name not in slices:
            raise SpecError(f"{spec.source}: saccade.{role} {name!r} is not an element")

    def index_of(position: float) -> float:
        return (position - x_min) / (x_max - x_min) * (n - 1)

    tau, h, beta, amp = (np.zeros(D) for _ in range(4))
    smoothed: list[tuple[slice, np.ndarray]] = []  # field, σ_q kernel (q may be 0: the layout stays)
    for name, el in model.elements.items():
        sl = slices[name]
        if not el.tau >= dt:  # Euler is stable only for Δt/τ <= 1 (NaN fails too)
            raise SpecError(f"{spec.source}: elements.{name}.tau must be >= the time step {dt:g}, got {el.tau!r}")
        tau[sl], h[sl], beta[sl] = el.tau, el.h, el.beta
        q = el.noise * math.sqrt(dt)
        sigma = el.noise_sigma if el.is_field else 0.0
        if sigma > 0:
            smoothed.append((sl, kernels.gauss_normalized(sigma, kernels.support_of(sigma))))
        amp[sl] = q  # every step adds q·√Δt·ξ (nodes, unsmoothed fields) or q·√Δt·(G ∗ ξ)
    convs: list[tuple[str, str, np.ndarray, np.ndarray | None]] = []
    sums = np.zeros((len(fields), D))  # Σ f(field) -> global terms and field -> node sums
    node_w = np.zeros((len(nodes), D))
    for c in model.couplings:
        src, tgt = c.source, c.target
        if isinstance(c, KernelCoupling):
            k = kernels.mexican_hat(c.c_exc, c.sigma_exc, c.c_inh, c.sigma_inh, c.support)
            mask = kernels.foveal_mask(n, c.mask_sigma) if c.mask_sigma > 0 else None
            convs.append((src, tgt, k, mask))
            if c.c_glob:
                if mask is not None:
                    raise SpecError(f"{spec.source}: a masked kernel coupling cannot have c_glob")
                sums[fields.index(src), slices[tgt]] -= c.c_glob
        elif isinstance(c, SumCoupling):
            sums[fields.index(src), slices[tgt]] += c.weight
        elif isinstance(c, PatternCoupling):
            centre = index_of(c.position) if c.position is not None else (n - 1) / 2
            node_w[nodes.index(src), slices[tgt]] += kernels.pattern(n, c.offset, c.amplitude, c.sigma, centre)
        elif isinstance(c, ScalarCoupling):
            node_w[nodes.index(src), slices[tgt]] += c.weight
        elif isinstance(c, PreshapeCoupling):
            continue  # a memory trace's feedback: traces.py
        else:  # a coupling kind model.py declares but the build does not compile
            raise SpecError(f"{spec.source}: cannot compile a {c.KIND!r} coupling")
    # one product for both: [Σ f of each field | f of each node] (a reduceat of the state) · [sum_w; node_w]
    pool_starts = np.array([slices[k].start for k in fields] + list(node_idx), np.intp)
    # The step works on t = tanh(β·u/2), f = (1 + t)/2, so every linear use of f takes t with half the weight
    # plus a constant: the product [pooled t | 1 | gate] · W with W = [pool_w/2; h + stimuli + the constant
    # parts; gated stimuli] · Δt/τ, and kernel spectra × Δt/τ / 2.
    rate = dt / tau
    sizes = np.diff([*pool_starts, D])
    W: np.ndarray = np.zeros((len(pool_starts) + 2, D), dtype)
    W[:-2] = 0.5 * np.vstack([sums, node_w]) * rate
    sp = compile_spectra(convs, slices, n, dtype)
    kc = KernelCouplings(sp, n, dtype, scale=0.5 * rate)
    # the pooled sums' and outputs' (1 + ...)/2, in a fixed order (no BLAS: kernels.ordered_dot says why)
    const = 0.5 * kernels.ordered_dot(sizes, np.vstack([sums, node_w])) * rate
    ones: np.ndarray = np.ones((1, D), dtype)
    coupled: np.ndarray = np.zeros((1, D), dtype)
    kc.add_to(ones, coupled)  # K ∗ (mask · 1/2) · Δt/τ: the couplings' constant part
    coords = np.linspace(x_min, x_max, n)
    return CompiledModel(
        spec=spec, declared=model, dt=dt, dtype=dtype, noise_method=noise_method, saccade=saccade,
        n=n, x_min=x_min, x_max=x_max, coords=coords, slices=slices, D=D, fields=fields, nodes=nodes,
        node_idx=node_idx,
        rate=(dt / tau).astype(dtype), decay=(1.0 - dt / tau).astype(dtype), h=h.astype(dtype),
        beta=beta.astype(dtype), neg_beta=(-beta).astype(dtype), half_beta=(0.5 * beta).astype(dtype),
        amp=amp.astype(dtype), noise_smoothed=smoothed, convs=convs,
        node_w=node_w.astype(dtype), sum_w=sums.astype(dtype), pool_starts=pool_starts,
        pool_w=np.vstack([sums, node_w]).astype(dtype), W=W, W_const=const + coupled[0], fft_len=sp.length,
        kernel_couplings=kc, traces=compile_traces(model, slices, dt / tau, dt, n, dtype, spec.source),
        r_col=slices[saccade.node].start, s_sl=slices[saccade.motor], on=2.0 * saccade.onset - 1.0,
        off=2.0 * saccade.offset - 1.0, sacc_x=coords.astype(dtype),
        sacc_units=kernels.offsets(n).astype(dtype) * saccade.gain)

