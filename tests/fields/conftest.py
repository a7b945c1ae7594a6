"""The fields tests' fixtures: `backend` runs a test once per simulator back end installed here.

Why one fixture: the simulator's behaviour (peaks form and relax, saccades are detected and reset, noise is
scaled, a reseed is a fresh start, a live change keeps the state) must hold on every back end (numpy, numba,
torch), the way nengo's tests take a `Simulator` fixture that another back end swaps in. A back end that cannot
run here is skipped with its reason (simulator.backends.available). Only the engine-behaviour tests take it;
the studies and the golden trials run on the default back end alone, so the default tier grows little.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence

import numpy as np
import pytest

from deixis_fields import STEP_MS, Simulator, build
from deixis_fields.simulator import BACKENDS, available
from deixis_fields.spec import ModelSpec, Saccade

DEVICE = {"torch": "cpu"}  # the device each back end runs on in the tests (a CUDA one is the gpu tier's)


@pytest.fixture(params=list(BACKENDS))
def backend(request: pytest.FixtureRequest) -> Iterator[str]:
    """A back end's name (numpy, numba, torch); skipped where it cannot run, saying why."""
    name = request.param
    why = available()[name]
    if why is not None:
        pytest.skip(why)
    if name != "torch":
        yield name
        return
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)  # a step's tensors are small: one thread (torch_backend.torch_device says why)
    yield name
    torch.set_num_threads(before)


@pytest.fixture
def simulate(backend: str) -> Callable[..., Simulator]:
    """Simulator(build(spec, dt, dtype, saccade, noise_method), seeds, trials, first_saccade) on `backend`."""
    def make(spec: ModelSpec, seeds: Sequence[int], trials: Sequence[int] | None = None,
             saccade: Saccade | None = None, first_saccade: bool = True, dt: float = STEP_MS,
             dtype: type = np.float64, noise_method: str | None = None) -> Simulator:
        return Simulator(build(spec, dt, dtype, saccade, noise_method), seeds, trials, first_saccade,
                         backend=backend, device=DEVICE.get(backend))
    return make
