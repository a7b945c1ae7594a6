"""The base of every wire message: versioning and the validation helpers that decoding runs.

Why a base: every message carries its schema version and the stamp of the camera frame it derives from, and
every decoder must reject what does not fit with one clear reason. Putting that here keeps each message a
plain declaration of fields.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence, Sized
from typing import Annotated, ClassVar, Protocol

import msgspec
from msgspec import Meta

MAX_SIM_TIME_S = 1.0e7  # about 116 days of sim time: beyond it a stamp is an error, not a time

# Constrained types: the decoder enforces their bounds and the JSON schema states them, from this one place.
# JSON Schema cannot say "finite" (JSON has no NaN); `x-finite` is this contract's keyword for it (schema.py).
_FIN = {"x-finite": True}
Finite = Annotated[float, Meta(extra_json_schema=_FIN)]
NonNegative = Annotated[float, Meta(ge=0.0, extra_json_schema=_FIN)]
Angle = Annotated[float, Meta(ge=-math.pi, le=math.pi, extra_json_schema=_FIN)]
Count = Annotated[int, Meta(ge=0)]
SimTime = Annotated[float, Meta(ge=-MAX_SIM_TIME_S, le=MAX_SIM_TIME_S, extra_json_schema=_FIN)]


class Stamp(msgspec.Struct, frozen=True):
    """Which camera frame a message derives from: its trial, its sequence number within it, and its sim time.

    Why a trial id beside seq: "seq went back to 0" is not a trial boundary a stage can trust (a missed frame 0,
    a reordering, a resend all look like one), so every stage keys its state on (trial, seq) and drops what
    belongs to another trial. A source with one endless stream (a camera) keeps trial 0.

    Why a run id: a source that restarts (robot_sim after a crash, or anew per scenario) counts its trials from
    0 again, which would look like late messages of an old trial. `run` is a number the source picks anew each
    time it starts (it seeds nothing); a stage that sees another run starts afresh. 0: the source does not say.
    """

    seq: Count
    sim_time_s: SimTime
    trial: Count = 0
    run: Annotated[int, Meta(ge=0, le=2**63 - 1)] = 0

    def __post_init__(self) -> None:
        if self.seq < 0:
            raise ValueError("seq must be >= 0")
        if self.trial < 0:
            raise ValueError("trial must be >= 0")
        finite("sim_time_s", self.sim_time_s)
        if abs(self.sim_time_s) > MAX_SIM_TIME_S:
            raise ValueError(f"sim_time_s must lie within +-{MAX_SIM_TIME_S:g} s, got {self.sim_time_s!r}")

    @property
    def key(self) -> tuple[int, int]:
        """(trial, seq): the order of frames across the trials of one run."""
        return (self.trial, self.seq)


def new_run_id() -> int:
    """A source's run id: random, never 0 (it identifies a start of the source; it seeds nothing)."""
    return int.from_bytes(os.urandom(7), "big") | 1


MAX_TRIAL_JUMP = 1000  # a run's trial id may run this far ahead of its highest so far; beyond, it is a forgery


class SourceRuns:
    """What a stage makes of `Stamp.run` and `Stamp.trial`, the one rule for every stage: the run it follows, the
    runs over, and how far a trial id may jump.

    `see(run, trial)` says "same" (the run followed, or a source that gives no run id: 0), "new" (the source
    started anew: the stage starts afresh, whatever the trial number), "stale" (a straggler of a run that is over)
    or "jump" (a trial id more than MAX_TRIAL_JUMP beyond the run's highest: refused and counted in `jumps`).

    Why the jump rule: trial ids count up by one per trial, so one stamp with trial 2**62 is no trial: taken, it
    would make every real frame after it "an old trial" for good. A new run may start at any trial (a stage that
    starts in the middle of a run sees its trial as the first), which is why who may start a new run is decided
    before this, by the publisher a stage follows (deixis_runtime.sources). Why a run may come back: a run
    retired by a new one that then falls silent while the old one goes on (`revive_after` messages of it in a
    row) was retired by mistake (a bogus run that got through), so it is followed again ("new").
    A source that gave no run id (0) and then gives one starts a new run, so a stage that began on run-0 stamps
    (an anonymous publisher) starts afresh when the real source's first stamp comes.
    """

    def __init__(self, max_trial_jump: int = MAX_TRIAL_JUMP, revive_after: int = 30) -> None:
        self.current: int | None = None
        self.retired: set[int] = set()
        self.restarts = 0
        self.jumps = 0
        self.max_trial_jump, self.revive_after = max_trial_jump, revive_after
        self._top: int | None = None  # the highest trial id of what is followed
        self._anonymous = False  # run-0 stamps were followed before any run id
        self._streak: tuple[int, int] = (0, 0)  # (a retired run, how many of its messages in a row)

    def see(self, run: int, trial: int | None = None) -> str:
        if run != 0 and run != self.current and run in self.retired:
            streak = self._streak[1] + 1 if self._streak[0] == run else 1
            self._streak = (run, streak)
            if streak < self.revive_after:
                return "stale"
            self.retired.discard(run)
            return self._start(run, trial)
        if run == 0 or run == self.current:
            if run == self.current:
                self._streak = (0, 0)
            if self.current is None:
                self._anonymous = True
            if trial is not None and self._top is not None and trial > self._top + self.max_trial_jump:
                self.jumps += 1
                return "jump"
            if trial is not None:
                self._top = trial if self._top is None else max(self._top, trial)
            return "same"
        if self.current is None and not self._anonymous:
            self.current, self._top = run, trial
            return "same"
        return self._start(run, trial)

    def _start(self, run: int, trial: int | None) -> str:
        old, self.current = self.current, run
        if old is not None:
            self.retired.add(old)
        self._anonymous = False
        self._top, self._streak = trial, (0, 0)
        self.restarts += 1
        return "new"


class Message(msgspec.Struct, kw_only=True):
    """A versioned message. Subclasses set VERSION and declare their fields; `v` travels on the wire."""

    VERSION: ClassVar[int] = 3
    v: int = 0

    def __post_init__(self) -> None:
        if self.v == 0:
            self.v = self.VERSION
        elif self.v != self.VERSION:
            raise ValueError(
                f"v: schema version {self.v} is not supported (this build speaks v{self.VERSION})"
            )
        self.check()

    def check(self) -> None:
        """Field checks beyond types (sizes, ranges, finiteness); raise ValueError naming the field."""


class Stamped(Protocol):
    """A message that carries a frame's stamp (every message of the contract but the base Message): what a
    consumer of any of them (the viewer, the experiment's observer) may read without knowing which it is."""

    @property
    def stamp(self) -> Stamp: ...


def finite(name: str, value: float | None) -> None:
    if value is not None and not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")


def finite_all(name: str, values: Sequence[float]) -> None:
    for i, x in enumerate(values):
        if not math.isfinite(x):
            raise ValueError(f"{name}[{i}] must be finite, got {x!r}")


def length(name: str, values: Sequence[object], n: int) -> None:
    if len(values) != n:
        raise ValueError(f"{name} must have {n} values, got {len(values)}")


def at_most(name: str, values: Sized, n: int) -> None:
    """A list or map built in Python (the decoder checks the wire's itself) holds at most `n` entries."""
    if len(values) > n:
        raise ValueError(f"{name} must have at most {n} entries, got {len(values)}")


def in_range(name: str, value: float, lo: float, hi: float) -> None:
    finite(name, value)
    if not lo <= value <= hi:
        raise ValueError(f"{name} must lie in [{lo:g}, {hi:g}], got {value:g}")
