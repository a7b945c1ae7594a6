"""The engine of 2-D retinotopic models (retina.toml): the 1-D Engine's interface over azimuth × elevation.

Why its own engine and not the 1-D one generalised: the 1-D engine's step is tuned to the bit for the paper's
301 samples (pooled products, FFT spectra, tanh outputs) and test_golden pins its trials; a 2-D model needs
other loops (separable convolutions, radial patterns, a 2-D saccade target). So the model file is read by the
same ModelSpec (the same elements and coupling kinds, plus `foveal` and the `ray` input), compiled here into
coefficient arrays with every Δt/τ folded in, and stepped by retina_step.run, m steps of a chunk per call.

What callers see is the 1-D Engine's: set_stimuli, step(n) → SaccadeEvents, done/select/batch/trial_ids,
onset/offset/amplitude/landing per row (landing: the target's azimuth; landing_y its elevation), reseed,
activations, set_param, release; and `remap(names, dx, dy)`, which shifts fields' states by a saccade vector.
Noise: `default_rng([seed, trial])` per trial, drawn per call in the order of the steps, so trial k of a batch
is trial k run alone, whatever the chunks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import Future
from dataclasses import dataclass

import numpy as np

from . import retina_step
from .retina import Grid, gauss_taps
from .retina_noise import noise_block, noise_pool
from .simulator import SaccadeEvent
from .spec import ModelSpec, Saccade, SpecError, Stimulus
from .spec.model import FovealCoupling, KernelCoupling, PatternCoupling, ScalarCoupling, SumCoupling

CHUNK_STEPS = 32  # steps per compiled call: the noise of a chunk of 32 trials (~3.6 MB) stays in cache


@dataclass(frozen=True)
class RetinaSaccade(SaccadeEvent):
    """A saccade of a 2-D model: `landing` is the target's azimuth, `landing_y` its elevation (degrees)."""

    landing_y: float = math.nan
    amplitude_y: float | None = None


class RetinaEngine:
    """A compiled 2-D model plus the state of a batch of trials (see the module docstring)."""

    def __init__(self, spec: ModelSpec, seeds: Sequence[int], trials: Sequence[int] | None = None,
                 saccade: Saccade | None = None, first_saccade: bool = True, dt: float = 1.0,
                 dtype: type = np.float64, noise_method: str | None = None) -> None:
        if dtype is not np.float64:
            raise SpecError(f"{spec.source}: the retina engine runs in float64 only")
        self.spec, self.dt, self.dtype, self.noise_method = spec, float(dt), dtype, "convolved"
        self.saccade, self.first_saccade = saccade or Saccade(), first_saccade
        seeds = list(seeds)
        self.trial_ids = np.arange(len(seeds)) if trials is None else np.asarray(list(trials))
        if len(self.trial_ids) != len(seeds) or not seeds:
            raise ValueError("need one seed per trial and at least one trial")
        self.rngs = [np.random.default_rng([int(s), int(k)]) for s, k in zip(seeds, self.trial_ids, strict=True)]
        model = spec.model()
        self.grid = Grid.of(model.space, f"{spec.source}: space")
        self.fields = [k for k, e in model.elements.items() if e.is_field]
        self.nodes = [k for k, e in model.elements.items() if not e.is_field]
        self.slices = {k: slice(i, i + 1) for i, k in enumerate(self.fields + self.nodes)}  # names, as Engine's
        for role in ("node", "motor"):
            if getattr(self.saccade, role) not in (self.nodes if role == "node" else self.fields):
                raise SpecError(f"{spec.source}: saccade.{role} {getattr(self.saccade, role)!r} is not a "
                                f"{'node' if role == 'node' else 'field'}")
        self.D = len(self.fields) * self.grid.size + len(self.nodes)
        self.compile()
        self.reset()

    # ---------------------------------------------------------------- build
    def compile(self) -> None:
        """The spec's numbers as coefficient arrays, each Δt/τ folded in; the state is kept."""
        self.model = model = self.spec.model()
        self.inputs_spec = model.inputs
        g, F, N, dt, src = self.grid, len(self.fields), len(self.nodes), self.dt, self.spec.source
        fi, ni = {k: i for i, k in enumerate(self.fields)}, {k: i for i, k in enumerate(self.nodes)}
        el = model.elements
        for name, e in el.items():
            if not e.tau >= dt:
                raise SpecError(f"{src}: elements.{name}.tau must be >= the time step {dt:g}, got {e.tau!r}")
        rate = {k: dt / e.tau for k, e in el.items()}
        self.rateF = np.array([rate[k] for k in self.fields])
        self.rateN = np.array([rate[k] for k in self.nodes])
        self.decF, self.decN = 1.0 - self.rateF, 1.0 - self.rateN
        self.betaF = np.array([el[k].beta for k in self.fields])
        self.betaN = np.array([el[k].beta for k in self.nodes])
        self.hF = np.array([el[k].h for k in self.fields])
        self.hN = np.array([el[k].h for k in self.nodes])
        self.ampF = np.array([el[k].noise * math.sqrt(dt) for k in self.fields])
        self.ampN = np.array([el[k].noise * math.sqrt(dt) for k in self.nodes])
        nz = [gauss_taps(el[k].noise_sigma) for k in self.fields]
        self.nz_S = np.array([t.size // 2 for t in nz], np.int64)
        self.nz_taps = _stack(nz)
        self.nz_on = np.array([el[k].noise != 0 for k in self.fields], np.int64)  # a field without noise: not smoothed
        GI, NN, FN = np.zeros((F, F)), np.zeros((N, N)), np.zeros((F, N))
        pats: list[tuple[int, int, np.ndarray]] = []
        fov: list[tuple[int, int, np.ndarray]] = []
        groups: dict[tuple[int, float, int], int] = {}
        taps: list[np.ndarray] = []
        sources: list[tuple[int, int, float, int]] = []  # group, source field, coefficient, mask index
        masks: list[np.ndarray] = []
        for i, c in enumerate(model.couplings):
            r = rate[c.target]
            if isinstance(c, KernelCoupling):
                mk = -1
                if c.mask_sigma > 0:
                    if c.c_glob:
                        raise SpecError(f"{src}: couplings[{i}]: a masked kernel coupling cannot have c_glob")
                    masks.append(g.foveal_mask(c.mask_sigma / 1.0))
                    mk = len(masks) - 1
                for strength, sigma in ((c.c_exc, c.sigma_exc), (-c.c_inh, c.sigma_inh)):
                    if strength == 0:
                        continue
                    t = gauss_taps(sigma, c.support)
                    key = (fi[c.target], float(sigma), t.size // 2)
                    if key not in groups:
                        groups[key] = len(taps)
                        taps.append(t)
                    sources.append((groups[key], fi[c.source], r * strength, mk))
                GI[fi[c.source], fi[c.target]] -= r * c.c_glob
            elif isinstance(c, SumCoupling):
                FN[fi[c.source], ni[c.target]] += r * c.weight
            elif isinstance(c, FovealCoupling):
                fov.append((fi[c.source], ni[c.target], r * c.weight * g.radial(0.0, 1.0, c.sigma)))
            elif isinstance(c, PatternCoupling):
                if c.position is not None:
                    raise SpecError(f"{src}: couplings[{i}]: a 2-D pattern is centred on the fovea (no position)")
                pats.append((ni[c.source], fi[c.target], r * g.radial(c.offset, c.amplitude, c.sigma)))
            elif isinstance(c, ScalarCoupling):
                if c.target in fi:
                    pats.append((ni[c.source], fi[c.target], np.full((g.ny, g.nx), r * c.weight)))
                else:
                    NN[ni[c.source], ni[c.target]] += r * c.weight
            else:
                raise SpecError(f"{src}: the retina engine cannot compile a {c.KIND!r} coupling")
        self.GI, self.NN, self.FN = GI, NN, FN
        shape = (g.ny, g.nx)
        self.pat_node = np.array([p[0] for p in pats], np.int64)
        self.pat_field = np.array([p[1] for p in pats], np.int64)
        self.pat = np.array([p[2] for p in pats]).reshape(len(pats), *shape)
        self.fov_field = np.array([q[0] for q in fov], np.int64)
        self.fov_node = np.array([q[1] for q in fov], np.int64)
        self.fov_w = np.array([q[2] for q in fov]).reshape(len(fov), *shape)
        keys = sorted(groups, key=groups.get)  # type: ignore[arg-type]
        self.g_tgt = np.array([k[0] for k in keys], np.int64)
        self.g_S = np.array([k[2] for k in keys], np.int64)
        self.g_taps = _stack(taps)
        self.gs_group = np.array([s[0] for s in sources], np.int64)
        self.gs_src = np.array([s[1] for s in sources], np.int64)
        self.gs_coef = np.array([s[2] for s in sources])
        self.gs_mask = np.array([s[3] for s in sources], np.int64)
        self.masks = np.array(masks).reshape(len(masks), *shape)
        self.offx = (np.arange(g.nx) - (g.nx - 1) / 2) * self.saccade.gain
        self.offy = (np.arange(g.ny) - (g.ny - 1) / 2) * self.saccade.gain
        self.xs, self.ys = g.xs, g.ys
        self.scratch = retina_step.scratch(g.ny, g.nx, int(self.g_S.max()))  # the step's
        self.nz_scratch = retina_step.scratch(g.ny, g.nx, int(self.nz_S.max()))  # the noise thread's
        if getattr(self, "stimuli", None) is not None:
            self.set_stimuli(self.stimuli)

    def set_param(self, name: str, value: float) -> None:
        """Change one named parameter live (refused atomically, as Engine.set_param)."""
        old = self.spec.overrides.get(name)
        self.spec.set_param(name, value)
        try:
            self.compile()
        except (SpecError, ValueError):
            self.spec.overrides.pop(name, None) if old is None else self.spec.overrides.__setitem__(name, old)
            self.compile()
            raise

    # ---------------------------------------------------------------- state
    def reseed(self, seeds: Sequence[int], trials: Sequence[int]) -> None:
        seeds, trials = list(seeds), list(trials)
        if len(seeds) != self.batch or len(trials) != self.batch:
            raise ValueError(f"reseed needs one seed and one trial per row ({self.batch})")
        self.trial_ids = np.asarray(trials)
        self.rngs = [np.random.default_rng([int(s), int(k)]) for s, k in zip(seeds, trials, strict=True)]
        self.reset()

    def reset(self) -> None:
        """Every activation at its resting level, step 0, no saccade, no stimuli."""
        B, g = len(self.rngs), self.grid
        self.t = 0
        self.U = np.tile(self.hF[None, :, None, None], (B, 1, g.ny, g.nx))
        self.V = np.tile(self.hN, (B, 1))
        self.in_sacc, self.done = np.zeros(B, np.bool_), np.zeros(B, np.bool_)
        self.acc = np.zeros((B, 2))
        self.onset, self.offset = np.full(B, -1), np.full(B, -1)
        self.amplitude, self.landing, self.landing_y = (np.full(B, np.nan) for _ in range(3))
        self.events: list[SaccadeEvent] = []
        self._pending: dict[int, tuple[int, float, float]] = {}
        self.set_stimuli([])

    @property
    def batch(self) -> int:
        return len(self.rngs)

    def select(self, keep: np.ndarray) -> None:
        """Keep only the trials at `keep` (row indices)."""
        keep = np.asarray(keep, dtype=np.intp)
        for name in ("U", "V", "in_sacc", "done", "acc", "onset", "offset", "amplitude", "landing", "landing_y",
                     "trial_ids"):
            setattr(self, name, getattr(self, name)[keep])
        self.rngs = [self.rngs[i] for i in keep]

    def release(self, names: Sequence[str]) -> None:
        """Set these elements back to their resting level h."""
        for name in names:
            if name in self.fields:
                i = self.fields.index(name)
                self.U[:, i] = self.hF[i]
            elif name in self.nodes:
                self.V[:, self.nodes.index(name)] = self.hN[self.nodes.index(name)]
            else:
                raise SpecError(f"{self.spec.source}: cannot release {name!r}: not an element")

    def remap(self, names: Sequence[str], dx: float, dy: float) -> None:
        """Shift these fields' states by a saccade vector (dx, dy) in model units: what was seen at p is seen at
        p − (dx, dy) once the eyes have moved by it (bilinear between samples; what comes in from outside the
        field is at rest). retina_patterns.shifted."""
        from .retina_patterns import shifted

        for name in names:
            if name not in self.fields:
                raise SpecError(f"{self.spec.source}: cannot remap {name!r}: not a field")
            i = self.fields.index(name)
            for b in range(self.batch):
                self.U[b, i] = shifted(self.U[b, i], dx / self.grid.step, dy / self.grid.step, self.hF[i])

    def set_stimuli(self, stimuli: Sequence[Stimulus]) -> None:
        """The external input from now on: the sum of these stimuli (replacing the previous set)."""
        from .retina_patterns import draw

        self.stimuli = list(stimuli)
        fixedF, suppF, fixedN, suppN = draw(self, self.stimuli)
        self.extF = (self.hF[:, None, None] + fixedF) * self.rateF[:, None, None]
        self.suppF = suppF * self.rateF[:, None, None]
        self.extN, self.suppN = (self.hN + fixedN) * self.rateN, suppN * self.rateN

    def activations(self, row: int = 0) -> dict[str, np.ndarray]:
        """One trial's activations by name (fields: (ny, nx) arrays, rows = elevation; nodes: 1-element)."""
        out = {k: self.U[row, i].copy() for i, k in enumerate(self.fields)}
        out.update({k: self.V[row, i:i + 1].copy() for i, k in enumerate(self.nodes)})
        return out

    # ---------------------------------------------------------------- dynamics
    def step(self, n: int = 1) -> list[SaccadeEvent]:
        """Advance every trial by n steps; the saccades that began or ended meanwhile, in time order."""
        new: list[SaccadeEvent] = []
        sizes = [min(CHUNK_STEPS, n - k) for k in range(0, n, CHUNK_STEPS)]
        ahead: Future | np.ndarray | None = noise_block(self, sizes[0]) if sizes else None
        for i, m in enumerate(sizes):
            raw = ahead.result() if isinstance(ahead, Future) else ahead
            # the next chunk's noise is drawn on a thread while this one integrates (the step releases the GIL)
            ahead = noise_pool().submit(noise_block, self, sizes[i + 1]) if i + 1 < len(sizes) else None
            ev = np.empty((self.batch * (m // 2 + 2), 7))
            count = retina_step.run(
                self.U, self.V, self.in_sacc, self.done, self.acc, self.t, m, raw, self.decF, self.betaF,
                self.ampF, self.decN, self.betaN, self.ampN, self.extF, self.suppF, self.extN, self.suppN,
                self.GI, self.NN, self.FN, self.pat_node, self.pat_field, self.pat, self.fov_field,
                self.fov_node, self.fov_w, self.g_tgt, self.g_S, self.g_taps, self.gs_group, self.gs_src,
                self.gs_coef, self.gs_mask, self.masks, self.nodes.index(self.saccade.node),
                self.fields.index(self.saccade.motor), self.saccade.onset, self.saccade.offset,
                self.first_saccade, self.offx, self.offy, self.xs, self.ys, ev, *self.scratch)
            new += self._events(ev[:count])
            self.t += m
        new.sort(key=lambda e: (e.onset if e.offset is None else e.offset, e.offset is not None, e.trial))
        self.events += [e for e in new if e.offset is not None]
        return new

    def _events(self, ev: np.ndarray) -> list[SaccadeEvent]:
        """The compiled loop's event rows as SaccadeEvents; the first saccade's numbers kept per row."""
        out: list[SaccadeEvent] = []
        for row_f, t_f, kind, lx, ly, ax, ay in ev:
            row, t = int(row_f), int(t_f)
            trial = int(self.trial_ids[row])
            if kind == 0:
                self._pending[trial] = (t, lx, ly)
                if self.onset[row] < 0:
                    self.onset[row], self.landing[row], self.landing_y[row] = t, lx, ly
                out.append(RetinaSaccade(trial, t, None, None, lx, landing_y=ly))
            else:
                t_on, lx, ly = self._pending.pop(trial, (-1, math.nan, math.nan))
                if self.offset[row] < 0:
                    self.offset[row], self.amplitude[row] = t, ax
                out.append(RetinaSaccade(trial, t_on, t, ax, lx, landing_y=ly, amplitude_y=ay))
        return out


def _stack(rows: list[np.ndarray]) -> np.ndarray:
    """Odd-length 1-D tap vectors left-aligned in one zero-padded (len, 2·Smax + 1) array (each read with its
    own S = len // 2)."""
    S = max([r.size // 2 for r in rows] + [0])
    out = np.zeros((max(1, len(rows)), 2 * S + 1))
    for i, r in enumerate(rows):
        out[i, :r.size] = r
    return out
