"""The resolved model: frozen, typed objects for the space, elements, couplings and inputs of a model file.

Why here: each key of a model file is declared once, as a dataclass field with its type, default and meaning
(keys.py's `key(...)`); the allowed keys, the required ones and the defaults the engine compiles with are all
read off these declarations (keys.build), so adding a key is one line and the check cannot drift from the
engine. spec.py reads the file and evaluates the numbers through `build`; builder/ compiles a `Model`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from .keys import Range, flag, integer, key, text

# The range of each kind of number (keys.Range), from what the model means by it. Bounds are an order of
# magnitude or more past every shipped model (iowa, paper at every age: largest strength 50, largest width 50
# samples, time constants 4.9-60 steps) and short of where the numbers stop meaning anything (a test's pure
# integrator has tau = 1e15).
TIME = Range(0.0, 1e15, "a time constant in steps: positive (the engine also needs it >= the time step), at "
             "most 1e15, where 1 - dt/tau is already 1 to float64's precision (a pure integrator): a larger one "
             "means nothing more", lo_open=True)
LEVEL = Range(-1e3, 1e3, "a resting level: the shipped models' are -5; past 1e3 the sigmoid is flat")
STEEPNESS = Range(0.0, 1e3, "the output's steepness: positive (0 makes a constant output, a negative one an "
                  "inverted sigmoid); past 1e3 it is a step function", lo_open=True)
NOISE = Range(0.0, 1e3, "a noise strength: >= 0 (its sign means nothing); past 1e3 the noise drowns any input")
WIDTH = Range(0.0, 1e4, "a width in samples: >= 0 (0: none); past 1e4 samples a Gaussian is flat over any "
              "space and its sampled kernel (8 sigma + 1 values) only costs memory")
GAIN = Range(-1e3, 1e3, "a strength: |c| <= 1e3, 20x the largest shipped one; past it activations leave the "
             "sigmoid's range and, with a gain of 1e300, overflow")
MAGNITUDE = Range(0.0, 1e3, "a kernel's strength: >= 0 (eq. (3) subtracts the inhibitory and global terms "
                  "itself, so a sign would turn inhibition into excitation), at most 1e3 as any gain")
SUPPORT = Range(0, 1e4, "a kernel half-width in samples, as a width")
THRESHOLD = Range(0.0, 1.0, "a threshold on a field's output σ(β·u), which lies in [0, 1] (0.5: activation 0)")


@dataclass(frozen=True, kw_only=True)
class Space:
    """The sampled feature dimension every field shares."""

    samples: int = key(help="number of samples, odd (the centre is a sample)", read=integer)
    min: float = key(help="position of the first sample")
    max: float = key(help="position of the last sample")
    unit: str = key("", help="what a position is in (documentation only)", read=text)
    samples_y: int = key(0, help="samples of a second dimension, odd (0: a 1-D space; retina.py's 2-D models)",
                         read=integer)
    min_y: float = key(0.0, help="position of the first sample of the second dimension")
    max_y: float = key(0.0, help="position of the last sample of the second dimension")


@dataclass(frozen=True, kw_only=True)
class Element:
    """A field (one activation per sample) or a node (one activation) of eq. (1)."""

    kind: str = key(help="'field' or 'node'", read=text)
    tau: float = key(help="time constant τ in steps (>= the time step: Euler is stable only for Δt/τ <= 1)",
                     valid=TIME)
    h: float = key(help="resting level h", valid=LEVEL)
    beta: float = key(help="steepness β of the output σ(β·u)", valid=STEEPNESS)
    noise: float = key(0.0, help="noise strength q (u gets q·√Δt·ξ per step)", valid=NOISE)
    noise_sigma: float = key(0.0, help="width σ_q of the noise's spatial smoothing, in samples (fields only)",
                              valid=WIDTH)

    @property
    def is_field(self) -> bool:
        return self.kind == "field"


@dataclass(frozen=True, kw_only=True)
class Coupling:
    """A weighted connection from the output of `source` to the input of `target`."""

    KIND: ClassVar[str] = ""
    ENDS: ClassVar[tuple[tuple[str, str], ...]] = ()  # (source kind, target kind) pairs it can join

    source: str = key(help="the element whose output is read", read=text)
    target: str = key(help="the element whose input gets it", read=text)


@dataclass(frozen=True, kw_only=True)
class KernelCoupling(Coupling):
    """Field → field, eq. (3): c_exc·N(σ_exc) − c_inh·N(σ_inh) convolved with the output, minus c_glob·Σf."""

    KIND: ClassVar[str] = "kernel"
    ENDS: ClassVar[tuple[tuple[str, str], ...]] = (("field", "field"),)

    c_exc: float = key(0.0, help="excitatory strength", valid=MAGNITUDE)
    sigma_exc: float = key(0.0, help="excitatory width, in samples", valid=WIDTH)
    c_inh: float = key(0.0, help="inhibitory strength", valid=MAGNITUDE)
    sigma_inh: float = key(0.0, help="inhibitory width, in samples", valid=WIDTH)
    c_glob: float = key(0.0, help="global inhibition: c_glob·Σ f(source) off every target sample", valid=MAGNITUDE)
    mask_sigma: float = key(0.0, help="width of the foveal mask on the source's output (0: no mask)", valid=WIDTH)
    support: int | None = key(None, help="kernel half-width in samples (default round(4·σ_max))", read=integer,
                              valid=SUPPORT)


@dataclass(frozen=True, kw_only=True)
class SumCoupling(Coupling):
    """Field → node: weight·Σ f(source)."""

    KIND: ClassVar[str] = "sum"
    ENDS: ClassVar[tuple[tuple[str, str], ...]] = (("field", "node"),)

    weight: float = key(help="the weight of the summed output", valid=GAIN)


@dataclass(frozen=True, kw_only=True)
class PatternCoupling(Coupling):
    """Node → field: f(source)·(offset + amplitude·Gauss(sigma, position))."""

    KIND: ClassVar[str] = "pattern"
    ENDS: ClassVar[tuple[tuple[str, str], ...]] = (("node", "field"),)

    offset: float = key(0.0, help="the pattern's constant part", valid=GAIN)
    amplitude: float = key(0.0, help="the Gaussian's height", valid=GAIN)
    sigma: float = key(0.0, help="the Gaussian's width, in samples", valid=WIDTH)
    position: float | None = key(None, help="the Gaussian's centre, model coordinates (default the centre)")


@dataclass(frozen=True, kw_only=True)
class ScalarCoupling(Coupling):
    """Node → node or node → field: weight·f(source) on every target sample."""

    KIND: ClassVar[str] = "scalar"
    ENDS: ClassVar[tuple[tuple[str, str], ...]] = (("node", "node"), ("node", "field"))

    weight: float = key(help="the weight of the node's output", valid=GAIN)


@dataclass(frozen=True, kw_only=True)
class PreshapeCoupling(Coupling):
    """Memory trace → field: weight·trace on every target sample (the trace fed back as a preshape)."""

    KIND: ClassVar[str] = "preshape"
    ENDS: ClassVar[tuple[tuple[str, str], ...]] = (("memory", "field"),)

    weight: float = key(help="the weight of the trace", valid=GAIN)


@dataclass(frozen=True, kw_only=True)
class FovealCoupling(Coupling):
    """Field → node: weight·Σ exp(−e²/2σ²)·f(source), e the eccentricity: what lies in the fovea drives the node
    (a 2-D model's foveated object driving the fixation node x; the 1-D engine does not compile it)."""

    KIND: ClassVar[str] = "foveal"
    ENDS: ClassVar[tuple[tuple[str, str], ...]] = (("field", "node"),)

    weight: float = key(help="the weight of the fovea-weighted summed output", valid=GAIN)
    sigma: float = key(help="the fovea's radius: the weighting Gaussian's width, in samples", valid=WIDTH)


COUPLINGS: dict[str, type[Coupling]] = {c.KIND: c for c in (KernelCoupling, SumCoupling, PatternCoupling,
                                                             ScalarCoupling, PreshapeCoupling, FovealCoupling)}


@dataclass(frozen=True, kw_only=True)
class MemoryTrace:
    """A memory trace over a field, as COSIVINA's MemoryTrace (a model file's `[traces.NAME]`).

    Where the source field's output f exceeds `threshold` the trace m builds towards it,
    m += Δt/τ_build·(f − m); elsewhere it decays, m −= Δt/τ_decay·m; and where the output exceeds the
    threshold nowhere (in a trial), the trace is left as it is: it only changes while the field holds a peak.
    A `preshape` coupling feeds it back into a field. Its state starts at 0 with every trial.
    """

    source: str = key(help="the field whose output builds the trace", read=text)
    tau_build: float = key(help="build-up time constant τ_build in steps (>= the time step)", valid=TIME)
    tau_decay: float = key(help="decay time constant τ_decay in steps (>= the time step)", valid=TIME)
    threshold: float = key(0.5, help="the output above which the trace builds (0.5: the field's activation 0)",
                           valid=THRESHOLD)


@dataclass(frozen=True, kw_only=True)
class Input:
    """An external input channel: protocol stimuli switch it on with a position and an amplitude."""

    SHAPE: ClassVar[str] = ""

    target: str = key(help="the element it drives", read=text)
    suppress_in_saccade: bool = key(False, help="off while a saccade runs (saccadic suppression)", read=flag)
    doc: str = key("", help="what the channel stands for", read=text)


@dataclass(frozen=True, kw_only=True)
class BoxInput(Input):
    """A boxcar of the stimulus's width, smoothed by c_smooth·N(σ_smooth) (IOWA's visual input)."""

    SHAPE: ClassVar[str] = "box"

    c_smooth: float = key(1.0, help="strength of the smoothing kernel", valid=MAGNITUDE)
    sigma_smooth: float = key(0.0, help="width of the smoothing kernel, in samples", valid=WIDTH)
    support: int | None = key(None, help="smoothing half-width in samples (default round(4·σ_smooth))",
                              read=integer, valid=SUPPORT)


@dataclass(frozen=True, kw_only=True)
class GaussInput(Input):
    """A Gaussian at the stimulus's position, its height amplitude × the stimulus's amplitude."""

    SHAPE: ClassVar[str] = "gauss"

    sigma: float = key(help="the Gaussian's width, in samples", valid=WIDTH)
    amplitude: float = key(1.0, help="height per unit of stimulus amplitude", valid=GAIN)


@dataclass(frozen=True, kw_only=True)
class LevelInput(Input):
    """The stimulus's amplitude on every sample of the target (a node's drive)."""

    SHAPE: ClassVar[str] = "level"


@dataclass(frozen=True, kw_only=True)
class RayInput(Input):
    """A ray from the stimulus's (position, y) in its `direction` (image angle, rad), its cross-section a
    Gaussian of width sigma, its start rounded by the same Gaussian (2-D models: a pointing estimate)."""

    SHAPE: ClassVar[str] = "ray"

    sigma: float = key(help="the ray's half-width: the cross-section's Gaussian width, in samples", valid=WIDTH)
    amplitude: float = key(1.0, help="height per unit of stimulus amplitude", valid=GAIN)


INPUTS: dict[str, type[Input]] = {c.SHAPE: c for c in (BoxInput, GaussInput, LevelInput, RayInput)}


@dataclass(frozen=True, kw_only=True)
class Model:
    """A model file with every number evaluated (variant and live overrides applied): what Engine compiles."""

    name: str
    space: Space
    elements: Mapping[str, Element]
    couplings: tuple[Coupling, ...]
    inputs: Mapping[str, Input]
    traces: Mapping[str, MemoryTrace] = dataclasses.field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """Plain dicts of every key, defaults filled in (ModelSpec.resolve's form)."""
        def plain(obj: Any, tag: dict[str, str]) -> dict[str, Any]:
            return {**tag, **dataclasses.asdict(obj)}

        out = {
            "space": dataclasses.asdict(self.space),
            "elements": {n: dataclasses.asdict(e) for n, e in self.elements.items()},
            "couplings": [plain(c, {"kind": c.KIND}) for c in self.couplings],
            "inputs": {n: plain(i, {"shape": i.SHAPE}) for n, i in self.inputs.items()},
        }
        if self.traces:  # only where a model has traces: the other models' dicts stay as they were
            out["traces"] = {n: dataclasses.asdict(t) for n, t in self.traces.items()}
        return out
