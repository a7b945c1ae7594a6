"""What a back end is: where the activations and the integrator live, and m steps of the batch.

The simulator calls a back end at these moments only: `load` (a model built or swapped in: bind or upload
its arrays), `inputs_changed` (the held stimuli, the last rows of the simulator's W), `noise_changed` (a new
noise block, a reset or a selection), `advance` (m steps inside the current block, events into `tagged`), and
to read or write the state it keeps (`get_u`, `set_u`, `get_row`, `get_fs_sum`, `set_fs_sum`, `select`,
`release`). The host back ends keep numpy arrays (HostBackend); a device one keeps tensors.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

import numpy as np

if TYPE_CHECKING:
    from ..simulator import Simulator


class Backend:
    """The interface (module docstring); a back end that cannot run here says why in `check`."""

    name: ClassVar[str] = ""
    memory_traces: ClassVar[bool] = True  # whether it steps memory traces (traces.py); one that cannot refuses them

    def __init__(self, sim: Simulator, device: str | None = None) -> None:
        self.sim = sim

    @classmethod
    def check(cls) -> None:
        """Raise ValueError saying why this back end cannot run here (nothing: it can)."""

    def load(self) -> None:
        """The simulator's model was built or swapped in."""

    def inputs_changed(self) -> None:
        """The simulator's W (its held stimuli's rows) changed."""

    def noise_changed(self) -> None:
        """The simulator's noise block changed (refilled, restarted, selected)."""

    def advance(self, m: int, tagged: list) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def get_u(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def set_u(self, u: np.ndarray) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def get_row(self, row: int) -> np.ndarray:
        return self.get_u()[row]

    def get_fs_sum(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def set_fs_sum(self, fs_sum: np.ndarray) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def select(self, keep: np.ndarray) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def release(self, slices: list[slice]) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


class HostBackend(Backend):
    """A back end whose state is numpy arrays in this process (numpy, numba): `u` is the array itself."""

    u: np.ndarray
    fs_sum: np.ndarray

    def __init__(self, sim: Simulator, device: str | None = None) -> None:
        if device not in (None, "cpu", "numpy"):
            raise ValueError(f"the {self.name} back end runs on the host, not on device {device!r}")
        super().__init__(sim, device)

    def get_u(self) -> np.ndarray:
        return self.u

    def set_u(self, u: np.ndarray) -> None:
        self.u = u

    def get_fs_sum(self) -> np.ndarray:
        return self.fs_sum

    def set_fs_sum(self, fs_sum: np.ndarray) -> None:
        self.fs_sum = fs_sum

    def select(self, keep: np.ndarray) -> None:
        self.u, self.fs_sum = self.u[keep], self.fs_sum[keep]

    def release(self, slices: list[slice]) -> None:
        h = self.sim.model.h
        for sl in slices:
            self.u[:, sl] = h[sl]
