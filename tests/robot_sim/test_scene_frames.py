"""The scene model holds every recorded scene to its stored frames: the same hand pose, object places and truth.

scene_frames.py recorded them (mocap poses and SceneTruth at every frame of 27 scenes: the shipped five, each
cue, the overrides users pass, varied and randomly sampled gestures) from the flat-field model that the
composition of objects and segments replaced; this is that comparison, kept as a regression test.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location("scene_frames", Path(__file__).with_name("scene_frames.py"))
assert _spec is not None and _spec.loader is not None
frames = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(frames)
CASES, DATA, record = frames.CASES, frames.DATA, frames.record

ATOL = 1e-9  # metres, quaternion units, pixels, radians and degrees: a float's last bits, not a different scene


@pytest.fixture(scope="module")
def stored() -> dict[str, np.ndarray]:
    with np.load(DATA) as f:
        return {k: f[k] for k in f.files}


@pytest.mark.parametrize("name", list(CASES))
def test_every_frame_is_as_recorded(stored, name):
    got = record(CASES[name]())
    for key in ("poses", "numbers"):
        want = stored[f"{name}/{key}"]
        assert got[key].shape == want.shape, (name, key)
        bad = ~np.isclose(got[key], want, rtol=0, atol=ATOL, equal_nan=True)
        frame = int(np.argwhere(bad)[0][0]) if bad.any() else None
        assert frame is None, f"{name} {key}: frame {frame} differs by {np.nanmax(np.abs(got[key] - want)):.3g}"
    assert (got["words"] == stored[f"{name}/words"]).all(), name
