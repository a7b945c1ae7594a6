"""Memory traces (a model file's `[traces.NAME]`, model.MemoryTrace): COSIVINA's MemoryTrace in the engine's step.

What a trace does, per trial and step, from the outputs f of its source field at that step (synchronous with
every other input, like the fields' own Euler step):

* where f > threshold (the field holds a peak there): m += Δt/τ_build·(f − m), building towards the output;
* elsewhere, while f exceeds the threshold somewhere: m −= Δt/τ_decay·m;
* where f exceeds the threshold nowhere in the trial: m stays (COSIVINA changes a trace only while its input
  has an active region), so a trace outlasts the peak that laid it down until a new peak forms.

A `preshape` coupling adds weight·m to its target field's input (the trace as it was at the step's start).

Why a separate state and not more samples of the simulator's state vector: the step (simulator/backends/) is laid
out as fields then nodes, pooled sums and kernel spectra over them; a trace is none of those (it has no resting
level, no sigmoid, no noise). So it is its own array, (batch, traces, samples), stepped by the same few numpy calls
on both the numpy and the compiled path (the same bits either way), and its feedback added to the state after the
fields' update: u ← ((u·(1 − Δt/τ) + inputs) + noise) + Δt/τ·w·m, the Euler step with the preshape as one more
input. A model without traces takes none of these calls.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..spec import SpecError
from ..spec.model import MemoryTrace, PreshapeCoupling


@dataclass(frozen=True)
class Feed:
    """One preshape coupling: trace k into the field at target (a slice of the state), weight × Δt/τ_target."""

    trace: int
    target: slice
    weight: np.ndarray  # (n,): w·Δt/τ of the target's samples


class Traces:
    """A model's compiled memory traces: their sources, rates and feeds, and the step on a chunk's rows."""

    def __init__(self, traces: Mapping[str, MemoryTrace], feeds: list[PreshapeCoupling],
                 slices: Mapping[str, slice], rate: np.ndarray, dt: float, n: int, dtype: type,
                 source: str) -> None:
        self.names = list(traces)
        self.n, self.dtype = n, dtype
        self.src: list[slice] = []
        self.t_thr: list[float] = []
        self.build: list[float] = []
        self.keep: list[float] = []
        for name, tr in traces.items():
            for which in ("tau_build", "tau_decay"):
                if not getattr(tr, which) >= dt:
                    raise SpecError(f"{source}: traces.{name}.{which} must be >= the time step {dt:g}, "
                                    f"got {getattr(tr, which)!r}")
            self.src.append(slices[tr.source])
            # the step holds t = tanh(β·u/2) = 2f − 1: f > θ ⟺ t > 2θ − 1
            self.t_thr.append(2.0 * tr.threshold - 1.0)
            self.build.append(dt / tr.tau_build)
            self.keep.append(1.0 - dt / tr.tau_decay)
        self.feeds = [Feed(self.names.index(c.source), slices[c.target],
                           (c.weight * rate[slices[c.target]]).astype(dtype)) for c in feeds]

    def state(self, batch: int) -> np.ndarray:
        """A fresh trace state: every trace 0 in every trial, (batch, traces, samples)."""
        return np.zeros((batch, len(self.names), self.n), self.dtype)

    def begin(self, f: np.ndarray, mem: np.ndarray) -> list[np.ndarray]:
        """Step the traces of a chunk from its outputs (f holds t = 2·f − 1); return each feed's Δt/τ·w·m,
        m the traces at the step's start, for `end` to add after the fields' update."""
        adds = [mem[:, fd.trace] * fd.weight for fd in self.feeds]
        for k, sl in enumerate(self.src):
            t = f[:, sl]
            active = t > self.t_thr[k]
            m = mem[:, k]
            out = (t + 1.0) * 0.5  # the source's output f
            built = m + (out - m) * self.build[k]
            decayed = m * self.keep[k]
            new = np.where(active, built, decayed)
            rows = active.any(axis=1)  # a trial with no active region leaves its trace as it is
            if rows.all():
                m[...] = new
            elif rows.any():
                m[rows] = new[rows]
        return adds

    def end(self, u: np.ndarray, adds: list[np.ndarray], f: np.ndarray | None = None,
            half_beta: np.ndarray | None = None) -> None:
        """Add each feed's preshape to the state; where f is given (the compiled step's next β·u/2), redo it
        for the changed samples."""
        for fd, a in zip(self.feeds, adds, strict=True):
            u[:, fd.target] += a
            if f is not None and half_beta is not None:
                np.multiply(u[:, fd.target], half_beta[fd.target], out=f[:, fd.target])


def compile_traces(model: Any, slices: Mapping[str, slice], rate: np.ndarray, dt: float, n: int, dtype: type,
                   source: str) -> Traces | None:
    """The model's traces and preshape couplings compiled, or None for a model with no trace."""
    feeds = [c for c in model.couplings if isinstance(c, PreshapeCoupling)]
    if not model.traces:
        return None
    return Traces(model.traces, feeds, slices, rate, dt, n, dtype, source)
