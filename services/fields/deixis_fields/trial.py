"""Running trials: a whole protocol over a batch of noisy trials, or one live trial driven step by step.

Batch (the CLI, the calibration, the bench)::

    setup = TrialSetup(ModelSpec.load("paper"), ProtocolSpec.load("paper"), seed=1)
    result = run_condition(setup, "incongruent", trials=300)
    result.onset            # (trials,) onset step of the first saccade, -1 if none before t_max
    result.landing          # (trials,) landing position (model coordinates) at onset

Live (the service, the experiment runner)::

    trial = LiveTrial(TrialSetup(ModelSpec.load("paper"), ProtocolSpec.load("paper"), seed=7), trial=0)
    trial.set_object(-2 * math.pi / 3)          # or None: nothing seen
    trial.set_pointing(edge=-math.pi / 6, flow=None)   # angles or None, optional strengths
    events = trial.advance(33)                  # -> [SaccadeEvent(trial, onset, offset, amplitude, landing)]
    trial.step, trial.activations(), trial.reset(seed=7, trial=1)

A live trial and trial k of a batch with the same seed see the same noise; the same held inputs give the
same saccade at the same step. Live inputs map onto the model's input channels named in the protocol file's
`[live]`-free convention: `object` (perception), `edge` and `flow` (pointing), plus every stimulus of the
protocol's `background` condition that is not one of these (e.g. the gaze-change drive), held throughout.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .builder import STEP_MS, build
from .noise import default_noise_method
from .simulator import SaccadeEvent, Simulator
from .simulator.backends.base import HostBackend
from .spec import ModelSpec, ProtocolSpec, Stimulus

LIVE_INPUTS = ("object", "edge", "flow", "fixation")
# the model input each live input drives: `fixation` is the fixation node's drive I_x
MODEL_INPUT = {"object": "object", "edge": "edge", "flow": "flow", "fixation": "fixation_drive"}


@dataclass(frozen=True)
class TrialSetup:
    """What every trial of a run is made of, in one object passed down (CLI → sweep → runs → engine, service →
    driver → live trial) instead of a chain of loose arguments that each layer repeats.

    Frozen: a run cannot change its setup halfway. `model` is the one mutable part, on purpose: live parameter
    changes (`params set`) reach the running engine through it.
    """

    model: ModelSpec
    protocols: ProtocolSpec
    seed: int = 0
    first_saccade: bool | None = None  # stop a trial at its first saccade's offset; None: the protocol's [stop]
    batch: int = 500  # trials integrated at once (run_condition)
    dtype: type = np.float64
    device: str = "numpy"  # the host, or a torch device ("cpu", "cuda", "cuda:N"): the torch back end
    dt: float = STEP_MS  # the Euler step in ms (builder/): τ and protocol times are in steps of 1 ms
    background: str = "background"  # the condition whose stimuli a live trial holds throughout
    backend: str | None = None  # the host's back end by name (numpy, numba; None: the default, numba where installed)

    @property
    def noise_method(self) -> str:
        """The noise method its engines take (noise.default_noise_method): results name it, so a seed's
        trials can be told apart from another method's with the same seed."""
        return default_noise_method(self.model)

    @property
    def stops_at_first_saccade(self) -> bool:
        return self.protocols.first_saccade if self.first_saccade is None else self.first_saccade

    def engine(self, trials: Sequence[int], seeds: Sequence[int] | None = None) -> Simulator:
        """A simulator for these trials (noise `default_rng([seed, trial])`), on the setup's device."""
        seeds = [self.seed] * len(trials) if seeds is None else seeds
        return make_engine(self.model, list(seeds), list(trials), self.protocols.saccade(),
                           self.stops_at_first_saccade, self.dtype, self.device, self.dt, self.backend)


@dataclass
class BatchResult:
    """First-saccade outcome of every trial of a batch (−1 / NaN where none happened before t_max)."""

    model: str
    protocol: str
    seed: int
    onset: np.ndarray
    offset: np.ndarray
    amplitude: np.ndarray
    landing: np.ndarray
    t_max: int
    noise_method: str  # the simulators' (Simulator.noise_method): the same seed gives other trials under another
    landing_y: np.ndarray | None = None  # a 2-D model's: the landing's second coordinate (retina: elevation)


def run_condition(setup: TrialSetup, name: str, trials: int,
                  progress: Callable[[int], Any] | None = None, t_max: int | None = None,
                  first: int = 0) -> BatchResult:
    """Trials first..first+trials-1 of condition `name` (first: 0), `setup.batch` at a time; trial k uses noise
    `default_rng([setup.seed, k])`, so a run split in chunks of trials (executor.py) gives the same trials.

    `setup.device` is "numpy" (the default: the host's back end) or a torch device ("cpu", "cuda", "cuda:N";
    the torch back end): the same trials, the same noise, the same saccades up to the devices' rounding.

    Finished trials (first saccade over, when the stop rule says so) are dropped from the batch as it goes.
    At `setup.batch` 1 one host simulator runs every trial, reseeded for each (Simulator.reseed: what a new one
    would be, without building one per trial). `progress(n)` is called with the number of trials finished in
    each batch. `t_max`: the window in place of the condition's (the experiment's trials and the model's must
    share one, else a slow pairing side is censored where the other is not).
    """
    cond, batch = setup.protocols.condition(name), setup.batch
    if t_max is not None:
        cond = dataclasses.replace(cond, t_max=int(t_max))
    keys = ("onset", "offset", "amplitude", "landing") + (("landing_y",) if setup.model.data["space"].get(
        "samples_y") else ())
    out: dict[str, list[np.ndarray]] = {k: [] for k in keys}
    kept: Simulator | None = None  # batch 1: the one simulator, reseeded for each trial
    for lo in range(first, first + trials, batch):
        ids = list(range(lo, min(first + trials, lo + batch)))
        if kept is not None and len(ids) == 1:
            eng = kept
            eng.reseed([setup.seed], ids)
        else:
            eng = setup.engine(ids)
        single = len(ids) == 1 and isinstance(eng, Simulator) and isinstance(eng.backend, HostBackend)
        res = {k: np.full(len(ids), -1 if k in ("onset", "offset") else np.nan) for k in out}
        changes = [*cond.change_steps(), cond.t_max + 1]
        over = False  # a single trial's first saccade is over (its engine is kept whole for the next trial)
        for t0, t1 in itertools.pairwise(changes):
            eng.set_stimuli(cond.active(t0))
            t = t0
            while t < t1 and eng.batch and not over:
                n = min(t1 - t, 25)
                eng.step(n)
                t += n
                if eng.done.any() and eng.first_saccade:
                    _harvest(eng, res, lo, eng.done)
                    if single:
                        over = True
                    else:
                        eng.select(np.flatnonzero(~eng.done))
            if not eng.batch or over:
                break
        if eng.batch and not over:
            _harvest(eng, res, lo, np.ones(eng.batch, bool))
        if single:
            kept = eng
        for k in out:
            out[k].append(res[k])
        if progress is not None:
            progress(len(ids))
    arrays = {k: np.concatenate(v) for k, v in out.items()}
    return BatchResult(setup.model.name, name, setup.seed, arrays["onset"].astype(int),
                       arrays["offset"].astype(int), arrays["amplitude"], arrays["landing"], cond.t_max,
                       setup.noise_method, arrays.get("landing_y"))


def make_engine(model: ModelSpec, seeds: list[int], trials: list[int] | None = None, saccade=None,
                first_saccade: bool = True, dtype: type = np.float64, device: str = "numpy",
                dt: float = STEP_MS, backend: str | None = None) -> Simulator:
    """A Simulator of the built model: on the host by `backend` (None: the default), or the torch back end
    on `device` when it names one (ValueError naming the problem if it cannot run)."""
    if model.data["space"].get("samples_y"):  # a 2-D retinotopic model (retina_engine.py)
        from .retina_engine import RetinaEngine

        if device != "numpy":
            raise ValueError(f"{model.name}: a 2-D model runs on the numpy device only")
        return RetinaEngine(model, seeds, trials, saccade, first_saccade, dt=dt, dtype=dtype)  # type: ignore
    built = build(model, dt, dtype, saccade)
    if device == "numpy":
        return Simulator(built, seeds, trials, first_saccade, backend)
    return Simulator(built, seeds, trials, first_saccade, "torch", device)


def _harvest(eng: Simulator, res: dict[str, np.ndarray], lo: int, mask: np.ndarray) -> None:
    rows = np.flatnonzero(mask)
    idx = eng.trial_ids[rows] - lo
    for k in res:
        res[k][idx] = getattr(eng, k)[rows]


class LiveTrial:
    """One trial whose inputs are set from outside between advances (see the module docstring)."""

    def __init__(self, setup: TrialSetup, trial: int = 0) -> None:
        """Trial `trial` of a setup (its first_saccade None: a live trial runs on past its saccades)."""
        if setup.first_saccade is None:
            setup = dataclasses.replace(setup, first_saccade=False)
        self.setup, self.model, self.protocols = setup, setup.model, setup.protocols
        cond = setup.background
        self.background = [s for s in setup.protocols.condition(cond).stimuli if s.input not in LIVE_INPUTS] \
            if cond in setup.protocols.names else []
        self.first_saccade = bool(setup.first_saccade)
        self.engine = setup.engine([trial])
        self.seed, self.trial = setup.seed, trial
        self._live: dict[str, Stimulus | None] = dict.fromkeys(LIVE_INPUTS)
        self._more: list[Stimulus] = []  # objects beyond the first (set_objects), same input channel
        self._gaze_drive: float | None = None  # I_g in place of the protocol's (set_gaze_drive), None: as it is
        self._apply()

    @property
    def step(self) -> int:
        """The last integrated model step (0 before the first)."""
        return self.engine.t

    def reset(self, seed: int | None = None, trial: int | None = None) -> None:
        """Back to step 0 at rest, no inputs, with fresh noise `default_rng([seed, trial])`."""
        self.seed = self.seed if seed is None else seed
        self.trial = self.trial if trial is None else trial
        self.engine.reseed([self.seed], [self.trial])
        self._live = dict.fromkeys(LIVE_INPUTS)
        self._more = []
        self._gaze_drive = None
        self._apply()

    def set_object(self, angle: float | None, strength: float = 1.0) -> None:
        """The seen object's position (model coordinates, radians for `paper`), or None for nothing seen."""
        self._more = []
        self._set("object", angle, strength)

    def set_objects(self, angles: Sequence[float], strength: float = 1.0) -> None:
        """Every seen object's position at once (a scene of several objects): each is one Gaussian of the
        object input; the first is what `inputs()["object"]` reports, the rest `more_objects()`."""
        for a in angles:
            if not np.isfinite(a):
                raise ValueError(f"object: position must be finite, got {a!r}")
        self._more = [Stimulus(MODEL_INPUT["object"], float(a), float(strength)) for a in angles[1:]]
        self._set("object", angles[0] if len(angles) else None, strength)

    def more_objects(self) -> list[tuple[float, float]]:
        """The held objects beyond the first: (position, strength) each."""
        return [(s.position, s.amplitude) for s in self._more]

    def set_fixation(self, level: float | None) -> None:
        """A foveated object: the fixation node's drive I_x at `level` (IOWA: 7), or None for none."""
        self._set("fixation", None if level is None else 0.0, 0.0 if level is None else level)

    def set_gaze_drive(self, level: float | None) -> None:
        """The gaze-change node's drive I_g at `level` in place of the protocol's (eyes.py rule 6), or None for
        the protocol's own; a background without a `gaze_drive` stimulus is left as it is."""
        if level is not None and not (np.isfinite(level) and level >= 0):
            raise ValueError(f"gaze_drive: level must be a finite number >= 0, got {level!r}")
        if level != self._gaze_drive:
            self._gaze_drive = None if level is None else float(level)
            self._apply()

    @property
    def gaze_drive(self) -> float | None:
        """The I_g held in place of the protocol's (None: the protocol's own)."""
        return self._gaze_drive

    def clear_inputs(self) -> None:
        """No live input at all (the eyes are moving), in one change of the stimuli."""
        self._live = dict.fromkeys(LIVE_INPUTS)
        self._more = []
        self._gaze_drive = None
        self._apply()

    def release(self, names: Sequence[str]) -> None:
        """Let these fields go back to rest (after the eyes moved: their peaks are at the old retinal places)."""
        self.engine.release([n for n in names if n in self.engine.slices])

    def set_pointing(self, edge: float | None, flow: float | None, edge_strength: float = 1.0,
                     flow_strength: float = 1.0) -> None:
        """The two networks' pointed angles (None where a network says nothing) and their strengths."""
        self._set("edge", edge, edge_strength, apply=False)
        self._set("flow", flow, flow_strength)

    @property
    def live_inputs(self) -> list[str]:
        """The live inputs this model has (a model without e.g. `edge` ignores that input)."""
        return [k for k in LIVE_INPUTS if MODEL_INPUT[k] in self.engine.inputs_spec]

    def _set(self, name: str, position: float | None, strength: float, apply: bool = True) -> None:
        if position is not None and not np.isfinite(position):
            raise ValueError(f"{name}: position must be finite, got {position!r}")
        self._live[name] = None if position is None else Stimulus(MODEL_INPUT[name], float(position), float(strength))
        if apply:
            self._apply()

    def _apply(self) -> None:
        known = self.engine.inputs_spec
        live = [s for s in self._live.values() if s is not None and s.input in known]
        more = [s for s in self._more if s.input in known] if self._live["object"] is not None else []
        level = self._gaze_drive
        background = self.background if level is None else \
            [dataclasses.replace(s, amplitude=level) if s.input == "gaze_drive" else s for s in self.background]
        self.engine.set_stimuli(background + live + more)

    def inputs(self) -> dict[str, tuple[float, float] | None]:
        """The held live inputs: name -> (position, strength) or None."""
        return {k: None if s is None else (s.position, s.amplitude) for k, s in self._live.items()}

    def advance(self, steps: int) -> list[SaccadeEvent]:
        """Integrate `steps` steps with the held inputs; saccade events that began or ended meanwhile."""
        if steps < 0:
            raise ValueError("steps must be >= 0")
        return self.engine.step(steps) if steps else []

    def activations(self) -> dict[str, np.ndarray]:
        return self.engine.activations(0)

    def set_param(self, name: str, value: float) -> None:
        self.engine.set_param(name, value)

    def rebuild(self) -> None:
        """Build the model again from its spec as it is now (after a refused change was rolled back)."""
        eng = self.engine
        if isinstance(eng, Simulator):
            eng.rebuild()
        else:  # the 2-D engine (retina_engine.py), not yet in the builder/simulator layout, calls it compile
            eng.compile()
