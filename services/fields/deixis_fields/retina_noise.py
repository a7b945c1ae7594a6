"""The retina engine's noise: each trial's normals, the fields' smoothed, drawn a chunk ahead on a thread.

Why a thread: a 2-D trial-step needs ~3,600 normals and four smoothing convolutions (~100 µs), about as much
as the step itself; both release the GIL (numpy's generators, numba's nogil loops), so while one chunk
integrates the next one's noise is made on the other core. Each trial draws from its own
`default_rng([seed, trial])` in the order of its steps, so trial k of a batch sees the noise of trial k alone
whatever the chunks; a finished trial draws no more.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING

import numpy as np

from . import retina_step

if TYPE_CHECKING:
    from .retina_engine import RetinaEngine

_POOL: ThreadPoolExecutor | None = None


def noise_block(eng: RetinaEngine, m: int) -> np.ndarray:
    """The next m steps' noise (B, m, D) of every row not finished: normals, the fields' parts smoothed by
    G_σq (retina_step.smooth); a finished row's part is left unset (it integrates no more steps)."""
    raw, g = np.empty((eng.batch, m, eng.D)), eng.grid
    for b in np.flatnonzero(~eng.done):
        eng.rngs[b].standard_normal((m, eng.D), out=raw[b])
        retina_step.smooth(raw[b], len(eng.fields), g.ny, g.nx, eng.nz_S, eng.nz_taps, eng.nz_on,
                           *eng.nz_scratch)
    return raw


def noise_pool() -> ThreadPoolExecutor:
    """The one thread that draws ahead (one is enough: the step is the other core's)."""
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(1, thread_name_prefix="deixis-retina-noise")
    return _POOL
