"""The old name of the simulator, kept for one release: Engine(spec, seeds, ...) builds a spec and simulates it.

New code builds and simulates in two steps (deixis_fields.builder.build, deixis_fields.simulator.Simulator); this
class is the two in one call, with the old constructor's arguments, for code written against it
(tests/fields/test_golden.py pins its trials through it). `h` can be set, as it could: a model with that resting
level is swapped in.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from .builder import MS_PER_S, STEP_MS, build
from .simulator import ROWS, SaccadeEvent, Simulator
from .spec import ModelSpec, Saccade

__all__ = ["MS_PER_S", "ROWS", "STEP_MS", "Engine", "SaccadeEvent"]


class Engine(Simulator):
    """Simulator(build(spec, dt, dtype, saccade, noise_method), seeds, trials, first_saccade, backend, device)."""

    def __init__(self, spec: ModelSpec, seeds: Sequence[int], trials: Sequence[int] | None = None,
                 saccade: Saccade | None = None, first_saccade: bool = True, dt: float = STEP_MS,
                 dtype: type = np.float64, noise_method: str | None = None, backend: str | None = None,
                 device: str | None = None) -> None:
        super().__init__(build(spec, dt, dtype, saccade, noise_method), seeds, trials, first_saccade, backend,
                         device)

    @property
    def h(self) -> np.ndarray:
        """The resting levels (the model's)."""
        return self.model.h

    @h.setter
    def h(self, value: np.ndarray) -> None:
        self.swap(dataclasses.replace(self.model, h=np.asarray(value, self.dtype)))
