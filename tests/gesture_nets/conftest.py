"""A small dataset rendered once per session by the real robot_sim and features core (about 15 s).

Its seed differs from the shipped dataset's (0), so its actors, angles and scenes are new to the shipped
weights: a held-out set generated in the test.
"""

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

HELD_OUT_SEED = 987


@pytest.fixture(scope="session")
def small_set():
    from deixis_gesture_nets.dataset import DatasetConfig, make_dataset

    frames, meta = make_dataset(
        DatasetConfig(actors=3, gestures_per_actor=6, negatives_per_actor=2, seed=HELD_OUT_SEED), progress=False
    )
    return frames, meta
