"""The simulator's back ends, by name: what integrates m steps of a batch (numpy, numba, torch).

Why a registry of names and not subclasses of the simulator: a back end differs from another only in how a
step's arithmetic runs (numpy calls, numba's compiled loops, torch tensors on a device); the model, the state,
the noise and the saccade detector are the simulator's, the same for all, so trial k sees the same noise
everywhere. A back end's module is imported only when it is asked for (torch is heavy, numba compiles), and
`available()` says which can run here and, for one that cannot, why.

* "numpy": numpy calls, chunk by chunk (numpy_backend.py);
* "numba": the same operations in compiled loops, the same bits (numba_backend.py; the default where numba
  imports, as every published result ran);
* "torch": the step on a torch device ("cpu", "cuda"), the same noise copied there (torch_backend.py).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..simulator import Simulator
    from .base import Backend
else:
    Backend = Any

# name -> "module:class", imported on first use
BACKENDS: dict[str, str] = {
    "numpy": "numpy_backend:NumpyBackend",
    "numba": "numba_backend:NumbaBackend",
    "torch": "torch_backend:TorchBackend",
}


def backend_class(name: str) -> type[Backend]:
    """The back end's class (ValueError: unknown, or it cannot be imported here, and why)."""
    if name not in BACKENDS:
        raise ValueError(f"unknown back end {name!r} (known: {', '.join(BACKENDS)})")
    module, cls = BACKENDS[name].split(":")
    try:
        return getattr(importlib.import_module(f"{__name__}.{module}"), cls)
    except ImportError as exc:
        raise ValueError(f"back end {name!r} cannot run here: {exc}") from exc


def available() -> dict[str, str | None]:
    """Every back end -> None where it can run here, else the reason it cannot."""
    out: dict[str, str | None] = {}
    for name in BACKENDS:
        try:
            backend_class(name).check()
            out[name] = None
        except ValueError as exc:
            out[name] = str(exc)
    return out


def default_backend() -> str:
    """"numba" where it imports (its loops give the numpy calls' bits, faster), else "numpy"."""
    try:
        backend_class("numba").check()
    except ValueError:
        return "numpy"
    return "numba"


def make_backend(name: str | None, sim: Simulator, device: str | None = None) -> Backend:
    """The back end `name` (None: default_backend()) for this simulator, on `device` (torch's; the host ones
    take none, or "cpu")."""
    cls = backend_class(name or default_backend())
    cls.check()
    return cls(sim, device)
