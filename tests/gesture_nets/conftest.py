"""A small dataset rendered once per session by the real robot_sim and features core (about 15 s).

Its seed differs from the shipped dataset's (0), so its actors, angles and scenes are new to the shipped
weights: a held-out set generated in the test.
"""

import pytest

HELD_OUT_SEED = 987


@pytest.fixture(scope="session")
def small_set():
    from deixis_gesture_lab.dataset import DatasetConfig, make_dataset

    frames, meta = make_dataset(
        DatasetConfig(actors=3, gestures_per_actor=6, negatives_per_actor=2, seed=HELD_OUT_SEED), progress=False
    )
    return frames, meta


@pytest.fixture(scope="module", autouse=True)
def one_torch_thread():
    """Training here runs on one thread, as `deixis gestures` runs it (cli._setup): the nets are so small that a
    second thread only waits for the first, and on a loaded 2-core machine the grid net's step took 165 ms on
    two threads against 12 ms on one."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _negatives(actors: int, negatives: int, eye_negatives: int, frames_per_clip: int):
    from deixis_gesture_lab.dataset import DatasetConfig, make_dataset

    frames, _ = make_dataset(
        DatasetConfig(actors=actors, first_actor=100, gestures_per_actor=0, negatives_per_actor=negatives,
                      eye_negatives_per_actor=eye_negatives, negative_frames=frames_per_clip, seed=HELD_OUT_SEED),
        progress=False,
    )
    return frames


@pytest.fixture(scope="session")
def negative_set():
    """Only frames where nobody points, of each kind (nobody, hand at rest, after a saccade, ball fixated),
    from new actors (the held-out seed): 3 actors x 4 clips x 8 frames, 3 clips a kind, about 4 s. Frames of a
    clip are near duplicates, so this checks that no clip of a kind is read as a gesture, not the rate."""
    return _negatives(actors=3, negatives=2, eye_negatives=2, frames_per_clip=8)


@pytest.fixture(scope="session")
def negative_set_full():
    """The same kinds at the size the rate floor needs: 4 actors x 12 clips x 4 frames (8-16 clips a kind),
    about 15 s (the slow tier)."""
    return _negatives(actors=4, negatives=4, eye_negatives=8, frames_per_clip=4)
