"""The base of every wire message: versioning and the validation helpers that decoding runs.

Why a base: every message carries its schema version and the stamp of the camera frame it derives from, and
every decoder must reject what does not fit with one clear reason. Putting that here keeps each message a
plain declaration of fields.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import ClassVar

import msgspec


class Stamp(msgspec.Struct, frozen=True):
    """Which camera frame a message derives from: the frame's sequence number and its sim time."""

    seq: int
    sim_time_s: float

    def __post_init__(self) -> None:
        if self.seq < 0:
            raise ValueError("seq must be >= 0")
        finite("sim_time_s", self.sim_time_s)


class Message(msgspec.Struct, kw_only=True):
    """A versioned message. Subclasses set VERSION and declare their fields; `v` travels on the wire."""

    VERSION: ClassVar[int] = 1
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


def in_range(name: str, value: float, lo: float, hi: float) -> None:
    finite(name, value)
    if not lo <= value <= hi:
        raise ValueError(f"{name} must lie in [{lo:g}, {hi:g}], got {value:g}")
