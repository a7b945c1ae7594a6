"""Feature-level augmentation of the edge net's training rows, and the validation split by whole actors."""

import numpy as np
import pytest
import torch

from deixis_gesture_lab.train_config import TrainConfig
from deixis_gesture_lab.training import augment, augmenting, train


def _rows(n: int = 64) -> torch.Tensor:
    gen = torch.Generator().manual_seed(3)
    return torch.rand(n, 196, generator=gen) * (torch.rand(n, 196, generator=gen) < 0.3)


def test_no_augmentation_is_the_default_and_each_kind_changes_the_rows_within_its_meaning() -> None:
    assert not augmenting(TrainConfig())
    x = _rows()
    gain = augment(x, TrainConfig(aug_gain_log_std=0.3), torch.Generator().manual_seed(0))
    ratio = gain.sum(1) / x.sum(1)
    assert torch.allclose(gain, x * ratio[:, None], atol=1e-6) and ratio.std() > 0.05  # one gain per row
    drop = augment(x, TrainConfig(aug_rf_dropout=0.5), torch.Generator().manual_seed(0)).reshape(-1, 49, 4)
    fields = x.reshape(-1, 49, 4)
    zeroed = (drop == 0).all(2) & (fields != 0).any(2)
    assert 0.3 < zeroed.float().sum() / (fields != 0).any(2).float().sum() < 0.7  # whole fields, about half
    assert torch.equal(drop[~zeroed & (fields != 0).any(2)], fields[~zeroed & (fields != 0).any(2)])
    noisy = augment(x, TrainConfig(aug_noise_std=0.01), torch.Generator().manual_seed(0))
    assert (noisy >= 0).all() and 0 < (noisy - x).abs().mean() < 0.01


def test_a_shift_moves_the_grid_one_receptive_field_and_brings_zeros_in() -> None:
    x = _rows(200)
    out = augment(x, TrainConfig(aug_shift=1.0), torch.Generator().manual_seed(1))
    grid, moved = x.reshape(-1, 7, 7, 4), out.reshape(-1, 7, 7, 4)
    for i in range(len(x)):
        ways = [torch.equal(moved[i, 1:], grid[i, :-1]) and not moved[i, 0].any(),
                torch.equal(moved[i, :-1], grid[i, 1:]) and not moved[i, -1].any(),
                torch.equal(moved[i, :, 1:], grid[i, :, :-1]) and not moved[i, :, 0].any(),
                torch.equal(moved[i, :, :-1], grid[i, :, 1:]) and not moved[i, :, -1].any()]
        assert sum(ways) == 1
    half = augment(x, TrainConfig(aug_shift=0.5), torch.Generator().manual_seed(1))
    assert 60 < int((half != x).any(1).sum()) < 140


def test_the_same_seed_gives_the_same_augmented_training(small_set) -> None:
    frames, _ = small_set
    cfg = TrainConfig(epochs=3, seed=2, aug_gain_log_std=0.2, aug_noise_std=0.002, aug_rf_dropout=0.1, aug_shift=0.2)
    a, b = train(frames, "edge", cfg), train(frames, "edge", cfg)
    plain = train(frames, "edge", TrainConfig(epochs=3, seed=2))
    x = torch.as_tensor(frames.edges[:20])
    with torch.no_grad():
        assert torch.equal(a.net(x), b.net(x)) and not torch.equal(a.net(x), plain.net(x))


def test_the_validation_split_can_hold_out_whole_actors(small_set) -> None:
    frames, _ = small_set
    r = train(frames, "edge", TrainConfig(epochs=2, val_split="actor", val_fraction=0.34))
    assert r.config["val_rows"] > 0 and r.config["train_rows"] > 0
    from deixis_gesture_lab.training import split_gestures

    held = split_gestures(frames.actor, 0.34, 0)
    assert set(np.unique(frames.actor[held])).isdisjoint(np.unique(frames.actor[~held]))


@pytest.mark.parametrize("bad", [{"val_split": "frame"}, {"aug_rf_dropout": 1.0}, {"aug_noise_std": -1.0},
                                 {"aug_shift": 1.5}])
def test_bad_augmentation_settings_raise(bad) -> None:
    with pytest.raises(ValueError):
        TrainConfig(**bad)
