"""The simulator's noise: per-trial random numbers drawn in blocks ahead of the dynamics, by a method named.

Every method draws from one `default_rng([seed, trial])` per trial, in blocks of steps (block.py), so trial k of a
batch sees exactly the noise of trial k run alone. The methods, by name (`METHODS`, the one registry):

* `"convolved"` (the default, every published result): D float64 white normals per step, one per unit and node;
  the smoothed fields' parts convolved with G_σq's taps in space (convolved.py).
* `"spectral"` (selectable, not the default: its onsets agree with convolved's over seeds 1-7, but every
  seed-level table of docs/results is a convolved one): smoothed fields synthesised from float32 normals on only
  the spectral modes the Gaussian keeps (spectral.py), ~2.5x fewer normals, no forward transform; the same
  variance per unit (edges included) and the same spatial correlation up to 1e-3 of the variance.

Which one runs: the simulator's `noise_method` argument, else the model file's `noise_method` key, else the
environment's DEIXIS_FIELDS_NOISE, else "convolved" (`default_noise_method`); a result names the method, so a
seed stays explainable.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

from ..spec.keys import SpecError
from .block import LOOKAHEAD_STEPS, MAX_BLOCK_BYTES, BlockNoise, Smoothed, block_steps
from .convolved import ConvolvedNoise
from .spectral import SpectralNoise

if TYPE_CHECKING:
    from ..spec import ModelSpec

__all__ = ["LOOKAHEAD_STEPS", "MAX_BLOCK_BYTES", "METHODS", "NOISE_METHODS", "BlockNoise", "ConvolvedNoise",
           "Smoothed", "SpectralNoise", "block_steps", "default_noise_method", "make_noise"]

METHODS: dict[str, type[BlockNoise]] = {cls.method: cls for cls in (SpectralNoise, ConvolvedNoise)}
NOISE_METHODS = tuple(METHODS)  # ("spectral", "convolved")


def make_noise(method: str, rngs: list[np.random.Generator], D: int, dtype: type,
               prefetch: bool = True, lookahead: int | None = None) -> BlockNoise:
    """The noise blocks of `method` (one of NOISE_METHODS) for these generators, D numbers a step each."""
    if method not in METHODS:
        raise ValueError(f"unknown noise method {method!r} (known: {', '.join(NOISE_METHODS)})")
    return METHODS[method](rngs, D, dtype, prefetch, lookahead)


def default_noise_method(spec: ModelSpec | None = None) -> str:
    """The model file's `noise_method`, else $DEIXIS_FIELDS_NOISE, else "convolved"."""
    method = (spec.data.get("noise_method") if spec is not None else None) or os.environ.get(
        "DEIXIS_FIELDS_NOISE") or "convolved"
    if method not in METHODS:
        raise SpecError(f"unknown noise method {method!r} (known: {', '.join(NOISE_METHODS)})")
    return method
